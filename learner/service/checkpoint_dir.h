// A run directory's numbered learner checkpoints (ckpt-NNNNNN.ckpt, NNNNNN =
// completed iterations), the same layout as `dehp train-local`.
#ifndef DEHP_LEARNER_SERVICE_CHECKPOINT_DIR_H_
#define DEHP_LEARNER_SERVICE_CHECKPOINT_DIR_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "dehp/v1/dehp.pb.h"

namespace dehp::service {

class CheckpointDir {
 public:
  // keep: newest numbered checkpoints kept after each Write (>= 1).
  CheckpointDir(std::string dir, int keep) : dir_(std::move(dir)), keep_(keep) {}

  // Writes ckpt-<iteration>.ckpt and head.ckpt atomically, then prunes the
  // oldest readable checkpoints beyond `keep`.
  absl::Status Write(const v1::LearnerCheckpoint& ckpt) const;

  // The newest checkpoint that reads back cleanly; corrupt ones are skipped
  // with a warning on stderr. *path names it. NOT_FOUND when the directory
  // holds no checkpoint file, DATA_LOSS when it holds some and none reads.
  absl::StatusOr<v1::LearnerCheckpoint> Newest(std::string* path) const;

  // Paths of the numbered checkpoint files, readable or not, oldest first.
  std::vector<std::string> Files() const;

  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  int keep_;
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_CHECKPOINT_DIR_H_
