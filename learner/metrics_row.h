// One row of a run's metrics.jsonl, written by one function for both
// trainers (the gRPC learner's TrainingLoop and `dehp train-local`), so the
// two files have the same keys. Non-finite values are written as null.
#ifndef DEHP_LEARNER_METRICS_ROW_H_
#define DEHP_LEARNER_METRICS_ROW_H_

#include <cstdint>
#include <string>
#include <vector>

#include "learner/ppo_updater.h"

namespace dehp {

// A held-out evaluation of one head version, as reported to the learner.
struct EvalSummary {
  int64_t version = 0;
  int64_t episodes = 0;
  double success = 0.0;
  double stage_success = 0.0;
  double mean_h = 0.0;
};

struct MetricsRow {
  int64_t iteration = 0;  // the iteration learned (its chunks were sampled by this version)
  int64_t version = 0;    // the head version it produced (iteration + 1)
  int64_t env_steps = 0;  // all iterations so far
  int64_t chunks = 0;     // this iteration
  int64_t episodes = 0;   // ended in this iteration
  double success = 0.0;
  double stage_success = 0.0;  // mean stages_done / num_stages
  double mean_h = 0.0;
  std::vector<int64_t> horizon_hist;  // index h - 1
  UpdateStats stats;
  double seconds = 0.0;  // since this process started training
  double time = 0.0;     // Unix time, seconds
  // The distributed learner only (left out of the row when `actors` is empty).
  std::vector<std::string> actors;
  int64_t max_lag = 0;
  std::vector<int64_t> lag_hist;
  // The distributed learner only: the evaluation reported since the previous
  // row, if any ("eval" and "best_eval" objects).
  bool has_eval = false;
  EvalSummary eval, best_eval;
};

// The row as one JSON object and a newline.
std::string MetricsJsonLine(const MetricsRow& r);

}  // namespace dehp

#endif  // DEHP_LEARNER_METRICS_ROW_H_
