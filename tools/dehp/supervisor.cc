#include "tools/dehp/supervisor.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"

namespace dehp::cli {
namespace fs = std::filesystem;
namespace {

// The directory of this executable, or "" if unknown.
fs::path SelfDir() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : self.parent_path();
}

}  // namespace

absl::StatusOr<std::string> FindBinary(const std::string& flag, const std::string& name,
                                       const std::string& build_subdir) {
  if (!flag.empty()) {
    if (access(flag.c_str(), X_OK) != 0) {
      return absl::NotFoundError(absl::StrCat("'", flag, "' is not an executable"));
    }
    return flag;
  }
  const fs::path dir = SelfDir();
  std::vector<fs::path> candidates = {dir / name, dir / ".." / build_subdir / name};
  if (const char* path = std::getenv("PATH")) {
    for (absl::string_view p : absl::StrSplit(path, ':'))
      candidates.push_back(fs::path(std::string(p)) / name);
  }
  for (const fs::path& c : candidates) {
    if (!c.empty() && access(c.c_str(), X_OK) == 0) return fs::weakly_canonical(c).string();
  }
  return absl::NotFoundError(absl::StrCat("cannot find ", name,
                                          " next to dehp, in the build tree "
                                          "or on PATH; pass --",
                                          build_subdir, "_bin=PATH"));
}

absl::Status Spawn(Child* c) {
  // Each start of a process begins its section of the (appended) log.
  {
    std::ofstream log(c->log, std::ios::app);
    log << "==== " << absl::FormatTime("%Y-%m-%dT%H:%M:%SZ", absl::Now(), absl::UTCTimeZone())
        << " dehp train: " << (c->restarts > 0 ? "restarting " : "starting ") << c->name
        << (c->restarts > 0 ? absl::StrCat(" (restart ", c->restarts, ")") : "") << " ====\n";
  }
  const pid_t pid = fork();
  if (pid < 0) return absl::InternalError(absl::StrCat("fork failed for ", c->name));
  if (pid == 0) {
    // Own process group: a terminal's Ctrl-C reaches only the supervisor,
    // which stops the children in order. Die with the supervisor.
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    const int fd = open(c->log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    std::vector<char*> args;
    for (std::string& a : c->argv) args.push_back(a.data());
    args.push_back(nullptr);
    execv(args[0], args.data());
    std::fprintf(stderr, "dehp train: cannot exec %s\n", args[0]);
    _exit(127);
  }
  c->pid = pid;
  c->started = absl::Now();
  return absl::OkStatus();
}

bool Exited(Child* c, int* status) {
  if (c->pid <= 0) return false;
  if (waitpid(c->pid, status, WNOHANG) == c->pid) {
    c->pid = -1;
    return true;
  }
  return false;
}

std::string Describe(int status) {
  if (WIFEXITED(status)) return absl::StrCat("exit code ", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return absl::StrCat("signal ", WTERMSIG(status));
  return "unknown status";
}

void Stop(Child* c, int sig, absl::Duration timeout) {
  if (c->pid <= 0) return;
  kill(c->pid, sig);
  const absl::Time end = absl::Now() + timeout;
  int status = 0;
  while (absl::Now() < end) {
    if (Exited(c, &status)) return;
    absl::SleepFor(absl::Milliseconds(50));
  }
  kill(c->pid, SIGKILL);
  waitpid(c->pid, &status, 0);
  c->pid = -1;
}

}  // namespace dehp::cli
