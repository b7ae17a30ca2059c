#include "tools/dehp/flags.h"

#include "absl/flags/flag.h"

ABSL_FLAG(std::string, config, "", "PolicySpec textproto (configs/*.textproto)");
ABSL_FLAG(std::string, out, "", "output file or directory");
ABSL_FLAG(std::string, policy, "", "policy checkpoint file");
ABSL_FLAG(std::string, dir, "", "weights directory (policy.textproto, weights/, norm/)");
ABSL_FLAG(uint64_t, seed, 1, "random seed");
ABSL_FLAG(int, batch, 0, "batch size (0 = the command's default)");
ABSL_FLAG(int, steps, 0, "training steps (0 = the command's default)");
ABSL_FLAG(int, threads, 2, "worker threads");
ABSL_FLAG(double, eta, -1.0, "DDIM eta (-1 = the command's default)");
ABSL_FLAG(double, seconds, 0.0, "seconds per measurement (0 = the command's default)");
ABSL_FLAG(bool, force, false, "overwrite existing output");
