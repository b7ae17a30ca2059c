// Resolves --task / --noise into a TaskConfig and builds the task.
#ifndef DEHP_TOOLS_DEHP_TASK_FLAGS_H_
#define DEHP_TOOLS_DEHP_TASK_FLAGS_H_

#include <cstdint>
#include <memory>

#include "absl/status/statusor.h"
#include "actor/task.h"
#include "dehp/v1/task.pb.h"

namespace dehp::cli {

// --task is a task name or a path ending in .textproto (a TaskConfig);
// --noise >= 0 overrides action_noise.
absl::StatusOr<v1::TaskConfig> TaskConfigFromFlags();

// Seed domains keep demonstration, training and evaluation episodes disjoint:
// the same --seed in different commands draws unrelated streams.
enum class SeedDomain : uint64_t { kDemo = 1, kTrain = 2, kEval = 3 };
uint64_t DomainSeed(uint64_t seed, SeedDomain domain);

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_TASK_FLAGS_H_
