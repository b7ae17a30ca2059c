// The learner's worker thread: take an iteration from the buffer →
// DehpLearner::Learn → advance the buffer to version v+1 → publish weights
// v+1 → append metrics → checkpoint every checkpoint_every iterations; while
// idle, evict silent actors. Learning never runs on a gRPC thread. The same
// loop serves sync and async mode (the buffer decides what an iteration
// holds); it records how old the learned chunks were.
//
// The learning thread only snapshots: the new head's tensors, the metrics
// row, the checkpoint message. Serialising and fanning out the weights runs
// on one SerialWorker, appending the row and writing the checkpoint (CRC,
// fsync, rename) on another, each in order, so that neither the disk nor
// the subscribers hold up the next iteration's learning. Both are drained
// before the run's end is notified and before FinalCheckpoint writes.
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
#include "learner/service/serial_worker.h"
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

  // Waits for the writes in flight, then writes a checkpoint of the current
  // state unless the newest one already holds it. Call after Join.
  absl::Status FinalCheckpoint() ABSL_LOCKS_EXCLUDED(mu_);

  void FillStatus(v1::LearnerStatus* status) const override;

 private:
  void Loop();
  // Snapshots the learner's state and posts its write to io_worker_.
  void PostCheckpoint() ABSL_LOCKS_EXCLUDED(mu_);
  // Writes c and records the outcome (on io_worker_, or after a drain).
  absl::Status WriteCheckpoint(const v1::LearnerCheckpoint& c) ABSL_LOCKS_EXCLUDED(mu_);

  std::shared_ptr<const v1::HeadWeights> Weights() const;

  const TrainingLoopOptions options_;
  DehpLearner* learner_;  // used only by the loop thread (and after Join)
  IterationBuffer* buffer_;
  WeightsPublisher* publisher_;
  CheckpointDir checkpoints_;
  absl::Notification finished_;
  std::thread thread_;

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
  // The iteration the newest written checkpoint holds.
  int64_t checkpointed_iteration_ ABSL_GUARDED_BY(mu_) = -1;
  // Where the time around learning goes: snapshots on the learning thread,
  // the rest on the workers (logged when the run ends).
  struct OffPathTimes {
    double snapshot_seconds = 0, publish_seconds = 0, metrics_seconds = 0, checkpoint_seconds = 0;
    int64_t checkpoints = 0;
  };
  OffPathTimes off_path_ ABSL_GUARDED_BY(mu_);
  void AddSeconds(double OffPathTimes::*field, absl::Duration d) ABSL_LOCKS_EXCLUDED(mu_);

  // Declared last: destroyed (drained) first, while what their jobs touch
  // still exists.
  SerialWorker publish_worker_{"dehp-publish", 2};
  SerialWorker io_worker_{"dehp-io", 4};
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_TRAINING_LOOP_H_
