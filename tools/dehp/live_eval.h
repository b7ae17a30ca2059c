// The evaluator `dehp train` runs beside the learner and actors: every
// eval_every head versions it takes the newest weights from the learner's
// StreamWeights (as a weights-only subscriber, which gates nothing),
// evaluates the sampled head on held-out evaluation seeds, appends the result
// to RUN/eval.jsonl, keeps the best head as RUN/head_best.ckpt and reports
// the newest and the best result to the learner (ReportEvaluation), which
// shows them in GetStatus and in metrics.jsonl. All work happens on its own
// thread.
#ifndef DEHP_TOOLS_DEHP_LIVE_EVAL_H_
#define DEHP_TOOLS_DEHP_LIVE_EVAL_H_

#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "actor/task.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/diffusion/policy.h"
#include "dehp/v1/service.grpc.pb.h"

namespace dehp::cli {

struct LiveEvalOptions {
  std::string run_dir;  // the learner's --out: eval.jsonl, head_best.ckpt, head.ckpt
  int eval_every = 10;  // head versions between evaluations (> 0)
  int episodes = 100;   // per evaluation, one evaluation seed
  uint64_t seed = 1;    // the evaluation seed (evaluation domain, as train-local's)
  int threads = 1;
  v1::HeadConfig head_config;  // the run's resolved head shape
  uint32_t base_policy_crc32c = 0;
  std::string token;  // for a learner that wants one
};

class LiveEvaluator {
 public:
  // task, policy and stub are borrowed and must outlive the evaluator.
  LiveEvaluator(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                v1::Learner::Stub* stub, LiveEvalOptions options);
  // Stop() and join.
  ~LiveEvaluator();

  // Reads RUN/eval.jsonl (a resumed run keeps its best so far and goes on
  // from its last evaluated version; a run without checkpoints starts it
  // anew) and starts the thread.
  absl::Status Start(bool resumed);
  // Training finished: evaluates the final head (RUN/head.ckpt) unless the
  // newest evaluation already is of it, then returns. Blocks.
  void Finish();
  // Interrupted: returns once an evaluation in progress has ended.
  void Stop();

  // "eval 63.0% @ v40 (best 63.0% @ v40)", or "" before the first evaluation.
  std::string Summary() const;

 private:
  void Loop();
  // Evaluates a head of `version` and records the result.
  void EvaluateHead(const ExecutionHorizonHead<float>& head, int64_t version,
                    const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors);
  bool Quitting() const;

  const actor::Task& task_;
  const diffusion::DiffusionPolicy& policy_;
  v1::Learner::Stub* stub_;
  const LiveEvalOptions options_;
  std::thread thread_;
  int64_t last_version_ = -1;  // newest version evaluated (thread only after Start)

  mutable absl::Mutex mu_;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  bool finish_ ABSL_GUARDED_BY(mu_) = false;
  bool have_best_ ABSL_GUARDED_BY(mu_) = false;
  v1::Evaluation last_ ABSL_GUARDED_BY(mu_);
  v1::Evaluation best_ ABSL_GUARDED_BY(mu_);
  bool warned_report_ = false;  // thread only
};

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_LIVE_EVAL_H_
