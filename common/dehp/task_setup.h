// The MuJoCo-free half of a run's set-up, shared by dehp-learner (which must
// not link the simulator), dehp-actor and the dehp CLI: the task argument,
// which task a policy was made for, the facts every process must agree on
// about a task (its name, stage count, episode limit and reward range), and
// loading a base policy checked against the task config. Building the task
// itself (MuJoCo) is actor/run_setup.h.
#ifndef DEHP_COMMON_DEHP_TASK_SETUP_H_
#define DEHP_COMMON_DEHP_TASK_SETUP_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/diffusion/policy.h"
#include "dehp/v1/checkpoint.pb.h"
#include "dehp/v1/task.pb.h"

namespace dehp {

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

// What every process knows about a task without simulating it. The actor's
// tasks take these from here (actor/tasks/*.cc), and a test checks that each
// built task's TaskSpec agrees.
struct TaskFacts {
  std::string name;
  int num_stages = 1;                         // sequential sub-goals; success = all done
  int max_steps = 0;                          // episode limit (the config's, or the task's default)
  double reward_min = 0.0, reward_max = 1.0;  // per env step
};
// InvalidArgument for an unknown task name or a max_steps out of [0, 100000].
absl::StatusOr<TaskFacts> TaskFactsFor(const v1::TaskConfig& config);

struct PolicyForTask {
  std::unique_ptr<diffusion::DiffusionPolicy> policy;
  v1::PolicyCheckpoint raw;    // the checkpoint as read (its recorded task config, if any)
  uint32_t policy_crc32c = 0;  // of the checkpoint file's bytes
};

// Loads the policy checkpoint at policy_path and checks the task it records
// against `config` (CheckSameTask; for a checkpoint that records only a task
// name, the name). With allow_task_mismatch a differing task is a warning.
// The shapes are the policy's own (obs_dim, action_dim, H).
absl::StatusOr<PolicyForTask> LoadPolicyForTask(const v1::TaskConfig& config,
                                                const std::string& policy_path,
                                                bool allow_task_mismatch = false);

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_TASK_SETUP_H_
