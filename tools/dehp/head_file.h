// Loads the horizon head of a learner checkpoint for evaluation.
#ifndef DEHP_TOOLS_DEHP_HEAD_FILE_H_
#define DEHP_TOOLS_DEHP_HEAD_FILE_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "actor/task.h"
#include "common/dehp/execution_horizon_head.h"
#include "dehp/v1/dehp.pb.h"

namespace dehp::cli {

struct HeadFile {
  v1::LearnerCheckpoint checkpoint;
  std::unique_ptr<ExecutionHorizonHead<float>> head;
};

// Fails with a message naming the file if it is unreadable or its shapes do
// not fit the task.
absl::StatusOr<std::unique_ptr<HeadFile>> LoadHeadFile(const std::string& path,
                                                       const actor::TaskSpec& spec);

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_HEAD_FILE_H_
