#include "actor/speed_cut_horizon.h"

#include <algorithm>
#include <cmath>

namespace dehp::actor {

int SpeedCut(const nn::MatrixF& chunk, int position_dims, double fraction, int min_h) {
  const int horizon = static_cast<int>(chunk.rows());
  const int dims = std::min<int>(position_dims, static_cast<int>(chunk.cols()));
  std::vector<double> speed(horizon, 0.0);
  double peak = 0.0;
  for (int i = 0; i < horizon; ++i) {
    double s = 0.0;
    for (int d = 0; d < dims; ++d) s += static_cast<double>(chunk(i, d)) * chunk(i, d);
    speed[i] = std::sqrt(s);
    peak = std::max(peak, speed[i]);
  }
  // Executing h actions ends after step h - 1; the cut at step i executes i + 1.
  for (int i = std::max(0, min_h - 1); i < horizon; ++i) {
    const bool below_left = i == 0 || speed[i] <= speed[i - 1];
    const bool below_right = i + 1 == horizon || speed[i] <= speed[i + 1];
    if (below_left && below_right && speed[i] <= fraction * peak) return i + 1;
  }
  return horizon;
}

void SpeedCutHorizon::Choose(const nn::MatrixF&, const nn::MatrixF& chunk_n,
                             const std::vector<Rng*>&, std::vector<int>* h,
                             std::vector<double>* logp) {
  const auto n = chunk_n.rows();
  const int action_dim = static_cast<int>(chunk_n.cols()) / horizon_;
  h->resize(n);
  logp->assign(n, 0.0);
  for (Eigen::Index b = 0; b < n; ++b) {
    // Row b of chunk_n is the chunk's H actions back to back.
    rows_n_.resize(horizon_, action_dim);
    for (int i = 0; i < horizon_; ++i) {
      for (int d = 0; d < action_dim; ++d) rows_n_(i, d) = chunk_n(b, i * action_dim + d);
    }
    action_norm_->Unnormalize(rows_n_, &rows_);
    (*h)[b] = SpeedCut(rows_, position_dims_, fraction_, min_h_);
  }
}

}  // namespace dehp::actor
