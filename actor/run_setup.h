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
#include "common/diffusion/policy.h"
#include "dehp/v1/task.pb.h"

namespace dehp::actor {

// A task name ("point_insert") or a path ending in .textproto (a TaskConfig).
absl::StatusOr<v1::TaskConfig> ParseTaskArgument(const std::string& task);

// The part of a TaskConfig that defines the task a policy is trained for:
// `config` with action_noise and max_steps cleared (evaluation choices).
v1::TaskConfig TaskIdentity(const v1::TaskConfig& config);

// OK when `given` defines the same task as `recorded` (TaskIdentity of both
// equal, unset fields counting as their defaults); otherwise an
// InvalidArgument error that names `what` (the file that recorded it) and the
// fields that differ.
absl::Status CheckSameTask(const v1::TaskConfig& recorded, const v1::TaskConfig& given,
                           const std::string& what);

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
