// The learner's record of its run's held-out evaluations. The evaluator
// (`dehp train` runs one beside the actors) evaluates the head every
// eval_every versions and reports the newest and the best result with the
// ReportEvaluation RPC; the board checks a report, keeps it for GetStatus and
// hands it once to the next metrics.jsonl row. Thread-safe.
#ifndef DEHP_LEARNER_SERVICE_EVALUATION_BOARD_H_
#define DEHP_LEARNER_SERVICE_EVALUATION_BOARD_H_

#include <cstdint>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "dehp/v1/service.pb.h"

namespace dehp::service {

class EvaluationBoard {
 public:
  explicit EvaluationBoard(int horizon) : horizon_(horizon) {}

  // INVALID_ARGUMENT, naming the field, for a report that cannot be true: an
  // evaluation of a version above published_version or below 0, a rate
  // outside [0, 1], a mean h outside [1, H], episodes < 1, a non-finite
  // number, or a "best" worse than "last". The board is unchanged then.
  absl::Status Record(const v1::EvaluationReport& report, int64_t published_version);

  // last_evaluation, best_evaluation and evaluations (nothing before the
  // first report).
  void FillStatus(v1::LearnerStatus* status) const;

  // The newest report not yet taken; false if none arrived since the last call.
  bool TakePending(v1::EvaluationReport* report);

 private:
  const int horizon_;
  mutable absl::Mutex mu_;
  v1::EvaluationReport report_ ABSL_GUARDED_BY(mu_);
  int64_t count_ ABSL_GUARDED_BY(mu_) = 0;
  bool pending_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_EVALUATION_BOARD_H_
