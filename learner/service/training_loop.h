// The learner's worker thread: take an iteration from the buffer →
// DehpLearner::Learn → advance the buffer to version v+1 → publish weights
// v+1 → append metrics → checkpoint every checkpoint_every iterations; while
// idle, evict silent actors. Learning never runs on a gRPC thread. The same
// loop serves sync and async mode (the buffer decides what an iteration
// holds); it records how old the learned chunks were.
#ifndef DEHP_LEARNER_SERVICE_TRAINING_LOOP_H_
#define DEHP_LEARNER_SERVICE_TRAINING_LOOP_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"
#include "dehp/v1/service.pb.h"
#include "learner/dehp_learner.h"
#include "learner/service/checkpoint_dir.h"
#include "learner/service/evaluation_board.h"
#include "learner/service/iteration_buffer.h"
#include "learner/service/status_source.h"
#include "learner/service/weights_publisher.h"

namespace dehp::service {

struct TrainingLoopOptions {
  v1::TrainConfig train_config;  // resolved
  std::string out_dir;           // metrics.jsonl and checkpoints
  uint32_t base_policy_crc32c = 0;
  std::string task;
  int64_t env_steps = 0;  // counters restored from a checkpoint
  int64_t chunks = 0;
  int num_stages = 1;
  // Where held-out evaluations arrive (may be null); each new report goes
  // into the next metrics.jsonl row.
  EvaluationBoard* evaluations = nullptr;
  // Called on the loop thread after the run's last iteration was published.
  std::function<void()> on_finished;
};

class TrainingLoop : public StatusSource {
 public:
  // All pointers are borrowed and must outlive the loop. Publishes the
  // learner's current weights at once, so actors can start.
  TrainingLoop(const TrainingLoopOptions& options, DehpLearner* learner, IterationBuffer* buffer,
               WeightsPublisher* publisher);
  ~TrainingLoop();

  void Start();
  // Returns once the thread has stopped: after the buffer was closed (the
  // iteration in progress, if any, completes first) or the run finished.
  void Join();
  // Notified when the last iteration of the run has been learned and
  // published; the thread then exits.
  const absl::Notification& finished() const { return finished_; }

  // Writes a checkpoint of the current state unless the newest one already
  // holds it. Call after Join.
  absl::Status FinalCheckpoint();

  void FillStatus(v1::LearnerStatus* status) const override;

 private:
  void Loop();
  absl::Status Checkpoint();
  std::shared_ptr<const v1::HeadWeights> Weights() const;

  const TrainingLoopOptions options_;
  DehpLearner* learner_;  // used only by the loop thread (and after Join)
  IterationBuffer* buffer_;
  WeightsPublisher* publisher_;
  CheckpointDir checkpoints_;
  absl::Notification finished_;
  std::thread thread_;
  int64_t checkpointed_iteration_ = -1;

  mutable absl::Mutex mu_;
  int64_t iteration_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t env_steps_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t chunks_ ABSL_GUARDED_BY(mu_) = 0;
  std::deque<double> success_ ABSL_GUARDED_BY(mu_);  // last 10 iterations
  std::deque<double> stage_fraction_ ABSL_GUARDED_BY(mu_);
  std::deque<std::vector<double>> stage_success_ ABSL_GUARDED_BY(mu_);
  std::vector<int64_t> lag_hist_ ABSL_GUARDED_BY(mu_);  // all iterations of this process
  int64_t episodes_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Time rate_start_ ABSL_GUARDED_BY(mu_);
  int64_t rate_steps_ ABSL_GUARDED_BY(mu_) = 0;
  double env_steps_per_second_ ABSL_GUARDED_BY(mu_) = 0.0;
  std::vector<int64_t> hist_ ABSL_GUARDED_BY(mu_);
  double mean_h_ ABSL_GUARDED_BY(mu_) = 0.0;
  UpdateStats last_ ABSL_GUARDED_BY(mu_);
  bool done_ ABSL_GUARDED_BY(mu_) = false;
  // Failed checkpoint writes (retried after every following iteration until
  // one succeeds) and the newest failure's message, "" once one succeeded.
  int64_t checkpoint_failures_ ABSL_GUARDED_BY(mu_) = 0;
  std::string checkpoint_error_ ABSL_GUARDED_BY(mu_);
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_TRAINING_LOOP_H_
