// The processes of one `dehp train` run on loopback: a dehp-learner and N
// dehp-actor processes, started, watched and restarted under a RestartPolicy,
// and stopped in order. A restarted learner resumes from its newest
// checkpoint on the same port, so the actors just reconnect. Used from one
// thread (the supervising main thread of `dehp train`).
#ifndef DEHP_TOOLS_DEHP_TRAIN_PROCESSES_H_
#define DEHP_TOOLS_DEHP_TRAIN_PROCESSES_H_

#include <csignal>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "tools/dehp/restart_policy.h"
#include "tools/dehp/supervisor.h"

namespace dehp::cli {

struct TrainProcessOptions {
  std::string learner_bin, actor_bin;
  std::string policy_path, task_file, config_file;
  std::string run_dir;  // the learner's --out: checkpoints, metrics, learner.port
  std::string log_dir;  // <process>.log for each process
  int actors = 1;
  int actor_threads = 1;
  int learner_threads = 1;
  bool async = false;  // an async learner does not wait for a fixed actor count
  bool fresh = false;  // the learner moves unreadable checkpoints aside
  // Each process gets its own copy.
  RestartPolicy restarts{5, absl::Seconds(600), absl::Seconds(1), absl::Seconds(30)};
};

class TrainingProcesses {
 public:
  explicit TrainingProcesses(TrainProcessOptions options);
  // Stops whatever still runs (StopAll), so that no return path leaks a child.
  ~TrainingProcesses() { StopAll(); }
  TrainingProcesses(const TrainingProcesses&) = delete;
  TrainingProcesses& operator=(const TrainingProcesses&) = delete;

  // Starts the learner, waits up to 120 s (or until *interrupted) for it to
  // write its port, then starts the actors against it. On an error nothing is
  // left running.
  absl::Status Start(const volatile std::sig_atomic_t* interrupted);
  // host:port of the learner, after Start.
  const std::string& address() const { return address_; }

  // One supervision pass. true: the learner exited 0 (training is done).
  // false: still training; a crashed process was restarted (or its backed-off
  // restart is pending), and `notice` got one line saying so. An error once a
  // process has crashed more than the policy allows, naming its log.
  absl::StatusOr<bool> Poll(const volatile std::sig_atomic_t* interrupted,
                            const std::function<void(const std::string&)>& notice);

  // After Poll returned true: the actors exit on "training done"; waits for
  // that, then stops any that did not.
  void StopAfterTraining();
  // Otherwise (Ctrl-C or a failure): the learner drains (finishes the
  // iteration it is learning and checkpoints), then the actors are stopped.
  void StopAll();

  int learner_restarts() const { return learner_.restarts; }
  int actor_restarts() const;

 private:
  absl::Status StartLearner(const volatile std::sig_atomic_t* interrupted);

  TrainProcessOptions options_;
  std::string port_file_;
  std::string address_;
  Child learner_;
  std::vector<Child> actors_;
};

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_TRAIN_PROCESSES_H_
