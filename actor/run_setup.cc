#include "actor/run_setup.h"

#include <cstdio>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/crc32c.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/log.h"
#include "common/text_config.h"
#include "google/protobuf/text_format.h"
#include "google/protobuf/util/message_differencer.h"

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

v1::TaskConfig TaskIdentity(const v1::TaskConfig& config) {
  v1::TaskConfig id = config;
  id.clear_action_noise();
  id.clear_max_steps();
  return id;
}

absl::Status CheckSameTask(const v1::TaskConfig& recorded, const v1::TaskConfig& given,
                           const std::string& what) {
  google::protobuf::util::MessageDifferencer diff;
  diff.set_message_field_comparison(google::protobuf::util::MessageDifferencer::EQUIVALENT);
  diff.set_float_comparison(google::protobuf::util::MessageDifferencer::EXACT);
  std::string report;
  diff.ReportDifferencesToString(&report);
  if (diff.Compare(TaskIdentity(recorded), TaskIdentity(given))) return absl::OkStatus();
  std::string recorded_text;
  google::protobuf::TextFormat::PrintToString(TaskIdentity(recorded), &recorded_text);
  for (char& c : recorded_text) c = c == '\n' ? ' ' : c;
  for (char& c : report) c = c == '\n' ? ';' : c;
  return absl::InvalidArgumentError(absl::StrCat(
      what, " was made for a different task than --task: ", report,
      " (recorded task: ", recorded_text, "); pass the recorded task, e.g. as a .textproto file"));
}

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
  absl::StatusOr<std::string> bytes = ReadFile(policy_path);
  if (!bytes.ok()) return bytes.status();
  r.policy_crc32c = Crc32c(*bytes);
  v1::PolicyCheckpoint raw;
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> policy =
      diffusion::LoadPolicy(policy_path, &raw);
  if (!policy.ok()) return policy.status();
  r.policy = std::move(*policy);
  const std::string what = absl::StrCat("policy '", policy_path, "'");
  if (raw.has_task_config()) {
    absl::Status same = CheckSameTask(raw.task_config(), config, what);
    if (!same.ok() && !allow_task_mismatch) return same;
    if (!same.ok()) {
      Log(LogLevel::kWarning, "warning (--allow_task_mismatch): %s\n",
          std::string(same.message()).c_str());
    }
  } else if (!raw.task().empty() && raw.task() != r.task->spec().name && raw.task() != "imported" &&
             raw.task() != "synthetic_reach") {
    return absl::InvalidArgumentError(
        absl::StrCat(what, " was trained on task ", raw.task(), ", not ", r.task->spec().name));
  }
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
