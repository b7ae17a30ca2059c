// What every program that runs a task with a frozen base policy does first:
// parse the task argument, build the task, load the policy and check that
// the two fit. Shared by dehp-actor, dehp-learner and the dehp CLI.
#ifndef DEHP_ACTOR_RUN_SETUP_H_
#define DEHP_ACTOR_RUN_SETUP_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "actor/task.h"
#include "common/dehp/task_setup.h"
#include "common/diffusion/policy.h"
#include "dehp/v1/task.pb.h"

namespace dehp::actor {

// The MuJoCo-free part (common/dehp/task_setup.h), here under its old names.
using ::dehp::CheckSameTask;
using ::dehp::ParseTaskArgument;
using ::dehp::TaskIdentity;

struct TaskAndPolicy {
  std::unique_ptr<Task> task;
  std::unique_ptr<diffusion::DiffusionPolicy> policy;
  uint32_t policy_crc32c = 0;  // of the checkpoint file's bytes
};

// Builds the task, loads the policy checkpoint at policy_path and checks its
// obs/action widths and H against the task, and the task itself against the
// one the checkpoint records (CheckSameTask; for a checkpoint that records
// only a task name, the name); errors name the file and task.
// With allow_task_mismatch a differing task is reported on stderr instead of
// refused (robustness studies: a policy evaluated under other physics).
absl::StatusOr<TaskAndPolicy> LoadTaskAndPolicy(const v1::TaskConfig& config,
                                                const std::string& policy_path,
                                                bool allow_task_mismatch = false);

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_RUN_SETUP_H_
