// Flags shared by the dehp subcommands; each command's --help lists the ones
// it reads. Parsed only in main().
#ifndef DEHP_TOOLS_DEHP_FLAGS_H_
#define DEHP_TOOLS_DEHP_FLAGS_H_

#include <cstdint>
#include <string>

#include "absl/flags/declare.h"
#include "absl/status/statusor.h"

ABSL_DECLARE_FLAG(std::string, config);
ABSL_DECLARE_FLAG(std::string, out);
ABSL_DECLARE_FLAG(std::string, policy);
ABSL_DECLARE_FLAG(std::string, dir);
ABSL_DECLARE_FLAG(uint64_t, seed);
ABSL_DECLARE_FLAG(int, batch);
ABSL_DECLARE_FLAG(int, steps);
ABSL_DECLARE_FLAG(int, threads);
ABSL_DECLARE_FLAG(double, eta);
ABSL_DECLARE_FLAG(double, seconds);
ABSL_DECLARE_FLAG(bool, force);
ABSL_DECLARE_FLAG(std::string, task);
ABSL_DECLARE_FLAG(int, episodes);
ABSL_DECLARE_FLAG(double, noise);
ABSL_DECLARE_FLAG(bool, keep_failed);
ABSL_DECLARE_FLAG(std::string, demos);
ABSL_DECLARE_FLAG(bool, resume);
ABSL_DECLARE_FLAG(int, envs);
ABSL_DECLARE_FLAG(int, h);
ABSL_DECLARE_FLAG(int, stop_after);
ABSL_DECLARE_FLAG(int, seeds);
ABSL_DECLARE_FLAG(std::string, head);

namespace dehp::cli {
// --episodes: the command's default when unset, an error when < 1.
absl::StatusOr<int> EpisodesFlag(int command_default);
// --steps: 0 when unset (keep the config's), an error when < 1.
absl::StatusOr<int> StepsFlag();
}  // namespace dehp::cli
ABSL_DECLARE_FLAG(std::string, hs);
ABSL_DECLARE_FLAG(std::string, noises);

#endif  // DEHP_TOOLS_DEHP_FLAGS_H_
