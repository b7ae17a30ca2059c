// A one-line progress display for long loops: rate, ETA and a status text.
// On a terminal it is redrawn in place; in a log it gets a line at every
// tenth of the work, and between them at the first Update a minute or more
// after the last line, so that a log of a 2-hour job still shows, about once a
// minute, that the job is alive (unless one unit of work takes longer).
#ifndef DEHP_TOOLS_DEHP_PROGRESS_H_
#define DEHP_TOOLS_DEHP_PROGRESS_H_

#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace dehp::cli {

class Progress {
 public:
  // Where and how it draws; the defaults are stderr and the wall clock.
  struct Sink {
    std::FILE* out = nullptr;         // nullptr: stderr; borrowed, outlives the Progress
    int tty = -1;                     // -1: ask isatty(out)
    std::function<absl::Time()> now;  // empty: absl::Now
    absl::Duration log_every = absl::Minutes(1);  // a log's line between tenths; <= 0: every update
  };

  Progress(std::string label, int64_t total);
  Progress(std::string label, int64_t total, Sink sink);
  // done units so far; text is appended (e.g. "loss 0.031").
  void Update(int64_t done, const std::string& text);
  // done units were finished before this run (a resumed job): the rate, the ETA and
  // Finish's count then cover only the work of this run. Call it before Update.
  void ResumeAt(int64_t done);
  void Finish(const std::string& text);

 private:
  absl::Time Now() const { return now_ ? now_() : absl::Now(); }

  std::string label_;
  int64_t total_;
  std::FILE* out_;
  bool tty_;
  std::function<absl::Time()> now_;
  absl::Duration log_every_;
  absl::Time start_;
  absl::Time last_draw_;
  int64_t resumed_ = 0;
  int64_t last_decile_ = -1;
};

// The time left of a job whose progress is read from outside, such as a learner's
// iteration count: the rate is measured from the first sample, so work done before
// it (by a run this one resumes) does not count.
class RemainingTime {
 public:
  // done of total units at now; nullopt until a sample shows progress since the first.
  std::optional<absl::Duration> Sample(int64_t done, int64_t total, absl::Time now);

 private:
  int64_t first_done_ = -1;
  absl::Time first_time_;
};

// "1h05m", "12m30s", "45s": a duration for a progress line.
std::string ShortDuration(absl::Duration d);

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_PROGRESS_H_
