// The process supervision behind `dehp train`: finding the learner and actor
// executables, starting a child in its own process group with its output
// appended to a log (each start a new section), polling for its exit, and
// stopping it with a signal and then SIGKILL.
#ifndef DEHP_TOOLS_DEHP_SUPERVISOR_H_
#define DEHP_TOOLS_DEHP_SUPERVISOR_H_

#include <sys/types.h>

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "tools/dehp/restart_policy.h"

namespace dehp::cli {

// flag if set, else NAME next to dehp (installed), in the build tree
// (build/tools/dehp -> build/learner, build/actor) or on PATH.
absl::StatusOr<std::string> FindBinary(const std::string& flag, const std::string& name,
                                       const std::string& build_subdir);

// A supervised child process; output appended to its log file.
struct Child {
  std::string name;
  std::vector<std::string> argv;
  std::string log;
  pid_t pid = -1;
  int restarts = 0;
  absl::Time started;
  RestartPolicy crashes{0, absl::ZeroDuration(), absl::ZeroDuration(), absl::ZeroDuration()};
  absl::Time restart_at = absl::InfiniteFuture();  // a restart is pending until then
};

// Starts c (own process group, dies with the supervisor, stdout and stderr
// appended to c->log after a "==== <time> dehp train: starting NAME ====" line).
absl::Status Spawn(Child* c);
// Non-blocking: true (and *status) if the child has exited.
bool Exited(Child* c, int* status);
// "exit code N" or "signal N".
std::string Describe(int status);
// Sends sig and waits up to timeout for the exit; SIGKILL after that.
void Stop(Child* c, int sig, absl::Duration timeout);

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_SUPERVISOR_H_
