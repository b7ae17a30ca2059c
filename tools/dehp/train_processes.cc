#include "tools/dehp/train_processes.h"

#include <sys/wait.h>

#include <algorithm>
#include <filesystem>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "common/file_io.h"

namespace dehp::cli {

namespace fs = std::filesystem;

TrainingProcesses::TrainingProcesses(TrainProcessOptions options)
    : options_(std::move(options)),
      port_file_((fs::path(options_.run_dir) / "learner.port").string()) {
  learner_.name = "dehp-learner";
  learner_.log = (fs::path(options_.log_dir) / "learner.log").string();
  learner_.argv = {
      options_.learner_bin, "--host=127.0.0.1", "--port=0",
      absl::StrCat("--policy=", options_.policy_path), absl::StrCat("--task=", options_.task_file),
      absl::StrCat("--config=", options_.config_file), absl::StrCat("--out=", options_.run_dir),
      // The mode and lag travel in the config file.
      absl::StrCat("--actors=", options_.async ? 0 : options_.actors),
      absl::StrCat("--learner_threads=", options_.learner_threads)};
  if (options_.fresh) learner_.argv.push_back("--fresh");
  learner_.crashes = options_.restarts;
  actors_.resize(options_.actors);
  for (int i = 0; i < options_.actors; ++i) {
    Child& a = actors_[i];
    a.name = absl::StrCat("actor-", i);
    a.log = (fs::path(options_.log_dir) / absl::StrCat(a.name, ".log")).string();
    a.crashes = options_.restarts;
  }
}

absl::Status TrainingProcesses::StartLearner(const volatile std::sig_atomic_t* interrupted) {
  std::error_code ec;
  fs::remove(port_file_, ec);
  absl::Status st = Spawn(&learner_);
  if (!st.ok()) return st;
  const absl::Time end = absl::Now() + absl::Seconds(120);
  int status = 0;
  while (absl::Now() < end && !*interrupted) {
    absl::StatusOr<std::string> port = ReadFile(port_file_);
    if (port.ok() && !absl::StripAsciiWhitespace(*port).empty()) {
      const std::string p(absl::StripAsciiWhitespace(*port));
      address_ = absl::StrCat("127.0.0.1:", p);
      // A restarted learner takes the same port, so the actors just
      // reconnect.
      learner_.argv[2] = absl::StrCat("--port=", p);
      return absl::OkStatus();
    }
    if (Exited(&learner_, &status)) {
      return absl::FailedPreconditionError(absl::StrCat("dehp-learner stopped at start-up (",
                                                        Describe(status), "); see ", learner_.log));
    }
    absl::SleepFor(absl::Milliseconds(100));
  }
  return absl::DeadlineExceededError(
      absl::StrCat("dehp-learner did not start listening; see ", learner_.log));
}

absl::Status TrainingProcesses::Start(const volatile std::sig_atomic_t* interrupted) {
  absl::Status s = StartLearner(interrupted);
  if (!s.ok()) {
    Stop(&learner_, SIGTERM, absl::Seconds(10));
    return s;
  }
  for (Child& a : actors_) {
    a.argv = {options_.actor_bin,
              absl::StrCat("--learner=", address_),
              absl::StrCat("--policy=", options_.policy_path),
              absl::StrCat("--task=", options_.task_file),
              absl::StrCat("--actor_id=", a.name),
              absl::StrCat("--threads=", std::max(1, options_.actor_threads)),
              "--give_up_seconds=120"};
    s = Spawn(&a);
    if (!s.ok()) {
      StopAll();
      return s;
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<bool> TrainingProcesses::Poll(
    const volatile std::sig_atomic_t* interrupted,
    const std::function<void(const std::string&)>& notice) {
  const double window_s = absl::ToDoubleSeconds(options_.restarts.window());
  int status = 0;
  if (Exited(&learner_, &status)) {
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return true;
    const RestartPolicy::Decision d = learner_.crashes.OnCrash(absl::Now());
    if (d.give_up) {
      return absl::InternalError(absl::StrCat("dehp-learner crashed ", d.recent, " times within ",
                                              window_s, " s (last: ", Describe(status), "); see ",
                                              learner_.log));
    }
    ++learner_.restarts;
    notice(absl::StrCat("dehp-learner stopped (", Describe(status),
                        "); restarting it from its checkpoint in ", absl::FormatDuration(d.delay)));
    absl::SleepFor(d.delay);  // the actors wait for it anyway
    absl::Status s = StartLearner(interrupted);
    if (!s.ok()) return absl::InternalError(s.message());
  }
  for (Child& a : actors_) {
    if (a.pid <= 0 && absl::Now() >= a.restart_at) {  // a backed-off restart is due
      a.restart_at = absl::InfiniteFuture();
      ++a.restarts;
      absl::Status s = Spawn(&a);
      if (!s.ok()) return s;
      continue;
    }
    if (!Exited(&a, &status)) continue;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) continue;  // training done
    const RestartPolicy::Decision d = a.crashes.OnCrash(absl::Now());
    if (d.give_up) {
      return absl::InternalError(absl::StrCat(a.name, " crashed ", d.recent, " times within ",
                                              window_s, " s (last: ", Describe(status), "); see ",
                                              a.log));
    }
    notice(absl::StrCat(a.name, " stopped (", Describe(status), "); restarting it in ",
                        absl::FormatDuration(d.delay)));
    a.restart_at = absl::Now() + d.delay;
  }
  return false;
}

void TrainingProcesses::StopAfterTraining() {
  for (Child& a : actors_) Stop(&a, 0, absl::Seconds(30));  // they exit on "training done"
  for (Child& a : actors_) Stop(&a, SIGTERM, absl::Seconds(5));
}

void TrainingProcesses::StopAll() {
  Stop(&learner_, SIGTERM, absl::Seconds(60));
  for (Child& a : actors_) Stop(&a, SIGTERM, absl::Seconds(5));
}

int TrainingProcesses::actor_restarts() const {
  int n = 0;
  for (const Child& a : actors_) n += a.restarts;
  return n;
}

}  // namespace dehp::cli
