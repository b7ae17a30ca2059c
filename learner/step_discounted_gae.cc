#include "learner/step_discounted_gae.h"

#include <cmath>

namespace dehp {

std::vector<double> ChunkRewards(absl::Span<const double> step_rewards,
                                 absl::Span<const int> horizons, double gamma) {
  std::vector<double> out;
  out.reserve(horizons.size());
  size_t t = 0;
  for (int h : horizons) {
    double r = 0.0;
    double discount = 1.0;
    for (int j = 0; j < h; ++j) {
      r += discount * step_rewards[t + j];
      discount *= gamma;
    }
    out.push_back(r);
    t += h;
  }
  return out;
}

GaeResult StepDiscountedGae(const ChunkSegment& s, double gamma, double lambda) {
  const size_t k = s.chunk_rewards.size();
  GaeResult out;
  out.deltas.resize(k);
  out.advantages.resize(k);
  out.returns.resize(k);
  double next_value = s.terminated ? 0.0 : s.bootstrap_value;
  double next_advantage = 0.0;
  for (size_t i = k; i-- > 0;) {
    const double h = s.horizons[i];
    out.deltas[i] = s.chunk_rewards[i] + std::pow(gamma, h) * next_value - s.values[i];
    out.advantages[i] = out.deltas[i] + std::pow(gamma * lambda, h) * next_advantage;
    out.returns[i] = s.values[i] + out.advantages[i];
    next_value = s.values[i];
    next_advantage = out.advantages[i];
  }
  return out;
}

}  // namespace dehp
