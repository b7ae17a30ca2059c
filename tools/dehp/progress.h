// A one-line progress display for long loops: rate, ETA and a status text,
// redrawn in place on a terminal and printed every ~10% otherwise.
#ifndef DEHP_TOOLS_DEHP_PROGRESS_H_
#define DEHP_TOOLS_DEHP_PROGRESS_H_

#include <cstdint>
#include <string>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace dehp::cli {

class Progress {
 public:
  Progress(std::string label, int64_t total);
  // done units so far; text is appended (e.g. "loss 0.031").
  void Update(int64_t done, const std::string& text);
  void Finish(const std::string& text);

 private:
  std::string label_;
  int64_t total_;
  absl::Time start_;
  absl::Time last_draw_;
  int64_t last_decile_ = -1;
  bool tty_;
};

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_PROGRESS_H_
