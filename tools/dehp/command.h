// The `dehp` command-line tool: one Command per subcommand.
#ifndef DEHP_TOOLS_DEHP_COMMAND_H_
#define DEHP_TOOLS_DEHP_COMMAND_H_

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace dehp::cli {

struct Command {
  const char* name;
  const char* summary;  // one line for `dehp help`
  const char* usage;    // full text for `dehp <name> --help`
  // args are the positional arguments left after flag parsing (args[0] is
  // the subcommand). A returned error is printed and exits 1.
  absl::Status (*run)(const std::vector<std::string>& args);
};

extern const Command kDemoCommand;
extern const Command kBenchCommand;
extern const Command kParityDumpCommand;
extern const Command kImportWeightsCommand;
extern const Command kExportWeightsCommand;
extern const Command kInspectCommand;
extern const Command kCollectCommand;
extern const Command kReplayCommand;
extern const Command kPretrainCommand;
extern const Command kEvalCommand;
extern const Command kSweepCommand;
extern const Command kTrainLocalCommand;
extern const Command kStatusCommand;
extern const Command kShutdownCommand;
extern const Command kTrainCommand;

// `dehp bench` re-executes itself without OpenBLAS's AVX2-limiting
// environment variables; call before parsing flags.
void MaybeReexecBench(int argc, char** argv);

// `dehp bench envs` (bench_envs.cc).
absl::Status RunEnvBench();
// `dehp bench service` (bench_service.cc).
absl::Status RunServiceBench();
absl::Status RunRolloutBench();
// `dehp bench learner` (bench_learner.cc).
absl::Status RunLearnerBench();
// `dehp bench load` and its load actors (bench_load.cc).
absl::Status RunLoadBench();
absl::Status RunLoadActor();

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_COMMAND_H_
