#include "tools/dehp/flags.h"

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"

ABSL_FLAG(std::string, config, "", "PolicySpec textproto (configs/*.textproto)");
ABSL_FLAG(std::string, out, "", "output file or directory");
ABSL_FLAG(std::string, policy, "", "policy checkpoint file");
ABSL_FLAG(std::string, dir, "", "weights directory (policy.textproto, weights/, norm/)");
ABSL_FLAG(uint64_t, seed, 1, "random seed");
ABSL_FLAG(int, batch, 0, "batch size (0 = the command's default)");
ABSL_FLAG(int, steps, -1, "training steps (unset: the command's default)");
ABSL_FLAG(int, threads, 2, "worker threads");
ABSL_FLAG(double, eta, -1.0, "DDIM eta (-1 = the command's default)");
ABSL_FLAG(double, seconds, 0.0, "seconds per measurement (0 = the command's default)");
ABSL_FLAG(bool, force, false, "overwrite existing output");
ABSL_FLAG(std::string, task, "point_insert",
          "task name (point_insert, multi_insertion, ...) or a TaskConfig .textproto file");
ABSL_FLAG(int, episodes, -1, "episodes (unset: the command's default)");
ABSL_FLAG(double, noise, -1.0, "action noise std on normalised actions (-1 = the task config's)");
ABSL_FLAG(bool, keep_failed, false, "collect: also write unsuccessful episodes");
ABSL_FLAG(std::string, demos, "", "demonstration dataset (.h5, robomimic layout)");
ABSL_FLAG(bool, resume, false, "continue from the newest checkpoint in the output directory");
ABSL_FLAG(int, envs, 0, "parallel environments (0 = the command's default)");
ABSL_FLAG(int, h, 0, "fixed execution horizon 1..H (eval without --head)");
ABSL_FLAG(int, seeds, 3, "evaluation seeds");
ABSL_FLAG(std::string, head, "", "trained head checkpoint (from dehp train-local)");
ABSL_FLAG(std::string, hs, "",
          "comma-separated fixed horizons (sweep; default 1,2,4,6,8,12,16 up to H)");
ABSL_FLAG(std::string, noises, "0,0.05,0.1,0.15", "comma-separated action-noise levels (sweep)");
ABSL_FLAG(int, stop_after, 0,
          "stop after this many steps/iterations in this invocation, checkpoint, and exit "
          "(time-sliced jobs; continue with --resume)");

namespace dehp::cli {

absl::StatusOr<int> EpisodesFlag(int command_default) {
  const int v = absl::GetFlag(FLAGS_episodes);
  if (v == -1) return command_default;
  if (v < 1) {
    return absl::InvalidArgumentError(absl::StrCat("--episodes must be >= 1, got ", v));
  }
  return v;
}

absl::StatusOr<int> StepsFlag() {
  const int v = absl::GetFlag(FLAGS_steps);
  if (v == -1) return 0;
  if (v < 1) return absl::InvalidArgumentError(absl::StrCat("--steps must be >= 1, got ", v));
  return v;
}

}  // namespace dehp::cli
