#include "actor/run_setup.h"

#include <cstdio>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/dehp/task_setup.h"

namespace dehp::actor {

absl::StatusOr<TaskAndPolicy> LoadTaskAndPolicy(const v1::TaskConfig& config,
                                                const std::string& policy_path,
                                                bool allow_task_mismatch) {
  if (policy_path.empty()) {
    return absl::InvalidArgumentError(
        "--policy=FILE (a checkpoint from dehp pretrain) is required");
  }
  TaskAndPolicy r;
  absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
  if (!task.ok()) return task.status();
  r.task = std::move(*task);
  absl::StatusOr<PolicyForTask> loaded =
      LoadPolicyForTask(config, policy_path, allow_task_mismatch);
  if (!loaded.ok()) return loaded.status();
  r.policy = std::move(loaded->policy);
  r.policy_crc32c = loaded->policy_crc32c;
  const TaskSpec& s = r.task->spec();
  absl::Status same =
      CheckSameChunkShape(r.policy->shape(), absl::StrCat("policy '", policy_path, "'"), s,
                          absl::StrCat("task ", s.name));
  if (!same.ok()) return same;
  return r;
}

}  // namespace dehp::actor
