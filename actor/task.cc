#include "actor/task.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "actor/tasks/bimanual_insertion.h"
#include "actor/tasks/leg_assembly.h"
#include "actor/tasks/multi_insertion.h"
#include "actor/tasks/point_insert.h"
#include "common/dehp/task_setup.h"

namespace dehp::actor {

void SetTaskFacts(const v1::TaskConfig& config, TaskSpec* spec) {
  const TaskFacts facts = *TaskFactsFor(config);
  spec->name = facts.name;
  spec->max_steps = facts.max_steps;
  spec->num_stages = facts.num_stages;
}

const char* KnownTaskNames() {
  return "point_insert, multi_insertion, bimanual_insertion, leg_assembly";
}

absl::StatusOr<std::unique_ptr<Task>> MakeTask(const v1::TaskConfig& config) {
  if (!(config.action_noise() >= 0.0 && config.action_noise() <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("task: action_noise must be in [0, 1], got ", config.action_noise()));
  }
  if (config.max_steps() < 0 || config.max_steps() > 100000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "task: max_steps must be in [0, 100000] (0 = task default), got ", config.max_steps()));
  }
  if (config.name() == "point_insert") return MakePointInsert(config);
  if (config.name() == "multi_insertion") return MakeMultiInsertion(config);
  if (config.name() == "bimanual_insertion") return MakeBimanualInsertion(config);
  if (config.name() == "leg_assembly") return MakeLegAssembly(config);
  return absl::InvalidArgumentError(
      absl::StrCat("task: unknown task '", config.name(), "' (known: ", KnownTaskNames(), ")"));
}

}  // namespace dehp::actor
