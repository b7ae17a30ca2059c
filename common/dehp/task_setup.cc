#include "common/dehp/task_setup.h"

#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "common/crc32c.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/file_io.h"
#include "common/log.h"
#include "common/text_config.h"
#include "google/protobuf/text_format.h"
#include "google/protobuf/util/message_differencer.h"

namespace dehp {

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

absl::StatusOr<TaskFacts> TaskFactsFor(const v1::TaskConfig& config) {
  if (config.max_steps() < 0 || config.max_steps() > 100000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "task: max_steps must be in [0, 100000] (0 = task default), got ", config.max_steps()));
  }
  TaskFacts f;
  f.name = config.name();
  int default_steps = 0;
  if (f.name == "point_insert") {
    f.num_stages = 1;
    default_steps = 200;
  } else if (f.name == "multi_insertion") {
    f.num_stages = 3;  // one per peg
    default_steps = 640;
  } else if (f.name == "bimanual_insertion") {
    f.num_stages = 3;
    default_steps = 300;
  } else if (f.name == "leg_assembly") {
    f.num_stages = 3;  // grasped, inserted, screwed
    default_steps = 1100;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("task: unknown task '", f.name,
                     "' (known: point_insert, multi_insertion, bimanual_insertion, leg_assembly)"));
  }
  f.max_steps = config.max_steps() > 0 ? config.max_steps() : default_steps;
  return f;
}

absl::StatusOr<PolicyForTask> LoadPolicyForTask(const v1::TaskConfig& config,
                                                const std::string& policy_path,
                                                bool allow_task_mismatch) {
  if (policy_path.empty()) {
    return absl::InvalidArgumentError(
        "--policy=FILE (a checkpoint from dehp pretrain) is required");
  }
  PolicyForTask r;
  absl::StatusOr<std::string> bytes = ReadFile(policy_path);
  if (!bytes.ok()) return bytes.status();
  r.policy_crc32c = Crc32c(*bytes);
  absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> policy =
      diffusion::LoadPolicy(policy_path, &r.raw);
  if (!policy.ok()) return policy.status();
  r.policy = std::move(*policy);
  const std::string what = absl::StrCat("policy '", policy_path, "'");
  if (r.raw.has_task_config()) {
    absl::Status same = CheckSameTask(r.raw.task_config(), config, what);
    if (!same.ok() && !allow_task_mismatch) return same;
    if (!same.ok()) {
      Log(LogLevel::kWarning, "warning (--allow_task_mismatch): %s\n",
          std::string(same.message()).c_str());
    }
  } else if (!r.raw.task().empty() && r.raw.task() != config.name() && r.raw.task() != "imported" &&
             r.raw.task() != "synthetic_reach") {
    return absl::InvalidArgumentError(
        absl::StrCat(what, " was trained on task ", r.raw.task(), ", not ", config.name()));
  }
  return r;
}

}  // namespace dehp
