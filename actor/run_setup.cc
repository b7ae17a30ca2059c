#include "actor/run_setup.h"

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "common/crc32c.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/text_config.h"

namespace dehp::actor {

absl::StatusOr<v1::TaskConfig> ParseTaskArgument(const std::string& task) {
  v1::TaskConfig config;
  if (absl::EndsWith(task, ".textproto")) {
    absl::Status s = LoadTextConfig(task, &config);
    if (!s.ok()) return s;
  } else {
    config.set_name(task);
  }
  return config;
}

absl::StatusOr<TaskAndPolicy> LoadTaskAndPolicy(const v1::TaskConfig& config,
                                                const std::string& policy_path) {
  if (policy_path.empty()) {
    return absl::InvalidArgumentError(
        "--policy=FILE (a checkpoint from dehp pretrain) is required");
  }
  TaskAndPolicy r;
  absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
  if (!task.ok()) return task.status();
  r.task = std::move(*task);
  absl::StatusOr<std::string> bytes = ReadFile(policy_path);
  if (!bytes.ok()) return bytes.status();
  r.policy_crc32c = Crc32c(*bytes);
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> policy =
      diffusion::LoadPolicy(policy_path);
  if (!policy.ok()) return policy.status();
  r.policy = std::move(*policy);
  const TaskSpec& s = r.task->spec();
  if (r.policy->obs_dim() != s.obs_dim || r.policy->action_dim() != s.action_dim ||
      r.policy->horizon() != s.horizon) {
    return absl::InvalidArgumentError(
        absl::StrFormat("policy '%s' has obs/action/H %d/%d/%d but task %s needs %d/%d/%d",
                        policy_path, r.policy->obs_dim(), r.policy->action_dim(),
                        r.policy->horizon(), s.name, s.obs_dim, s.action_dim, s.horizon));
  }
  return r;
}

}  // namespace dehp::actor
