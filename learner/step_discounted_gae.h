// Chunk-level returns and advantages of the SMDP (paper, Approach):
//   R_k = sum_{j < h_k} gamma^j r_{t_k + j}
//   delta_k = R_k + gamma^{h_k} V(s_{k+1}) - V(s_k)
//   A_k = sum_l (gamma lambda)^{t_{k+l} - t_k} delta_{k+l}
//   return target G_k = V_old(s_k) + A_k
// h_k here is the number of env steps chunk k actually ran (an episode can
// end inside a chunk). Pure functions over one segment of one episode.
#ifndef DEHP_LEARNER_STEP_DISCOUNTED_GAE_H_
#define DEHP_LEARNER_STEP_DISCOUNTED_GAE_H_

#include <vector>

#include "absl/types/span.h"

namespace dehp {

// R_k for consecutive chunks: step_rewards has sum(horizons) entries.
std::vector<double> ChunkRewards(absl::Span<const double> step_rewards,
                                 absl::Span<const int> horizons, double gamma);

struct ChunkSegment {
  std::vector<double> chunk_rewards;  // R_k, k = 0..K-1
  std::vector<int> horizons;          // executed env steps h_k >= 1
  std::vector<double> values;         // V_old(s_k)
  // V_old(s_K) after the last chunk: used when the segment ends by time-limit
  // truncation or is cut mid-episode; ignored when terminated.
  double bootstrap_value = 0.0;
  bool terminated = false;  // the episode terminated at the segment's end
};

struct GaeResult {
  std::vector<double> deltas;
  std::vector<double> advantages;
  std::vector<double> returns;  // values + advantages
};

// Backward recursion A_k = delta_k + (gamma lambda)^{h_k} A_{k+1}, which is
// the sum above because t_{k+1} - t_k = h_k.
GaeResult StepDiscountedGae(const ChunkSegment& segment, double gamma, double lambda);

}  // namespace dehp

#endif  // DEHP_LEARNER_STEP_DISCOUNTED_GAE_H_
