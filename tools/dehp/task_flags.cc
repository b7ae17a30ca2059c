#include "tools/dehp/task_flags.h"

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "actor/run_setup.h"
#include "common/text_config.h"
#include "tools/dehp/flags.h"

namespace dehp::cli {

absl::StatusOr<v1::TaskConfig> TaskConfigFromFlags() {
  absl::StatusOr<v1::TaskConfig> parsed = actor::ParseTaskArgument(absl::GetFlag(FLAGS_task));
  if (!parsed.ok()) return parsed.status();
  v1::TaskConfig config = *parsed;
  const double noise = absl::GetFlag(FLAGS_noise);
  if (noise >= 0.0) config.set_action_noise(noise);
  if (noise < 0.0 && noise != -1.0) {
    return absl::InvalidArgumentError(absl::StrCat("--noise must be >= 0, got ", noise));
  }
  return config;
}

uint64_t DomainSeed(uint64_t seed, SeedDomain domain) {
  // splitmix64 finaliser over (seed, domain).
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(domain) * 0xD1B54A32D192ED03ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace dehp::cli
