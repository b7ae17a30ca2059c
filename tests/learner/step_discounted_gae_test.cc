// Chunk-level returns and GAE held to the paper's statements: return
// invariance (Proposition 1) and the three limits of the estimator.
#include "learner/step_discounted_gae.h"

#include <cmath>

#include "common/rng.h"
#include "gtest/gtest.h"

namespace dehp {
namespace {

struct RandomEpisode {
  std::vector<double> step_rewards;
  std::vector<int> horizons;
};

RandomEpisode MakeEpisode(Rng* rng, int chunks, int max_h) {
  RandomEpisode e;
  for (int k = 0; k < chunks; ++k) {
    const int h = 1 + static_cast<int>(rng->UniformInt(max_h));
    e.horizons.push_back(h);
    for (int j = 0; j < h; ++j) {
      // sparse-ish rewards, like the tasks' binary success reward
      e.step_rewards.push_back(rng->Uniform() < 0.2 ? rng->Normal() : 0.0);
    }
  }
  return e;
}

// Textbook per-step GAE over a sequence with per-step discount g and trace l.
std::vector<double> TextbookGae(const std::vector<double>& r, const std::vector<double>& v,
                                double bootstrap, double g, double l) {
  std::vector<double> a(r.size());
  double next = 0.0;
  for (size_t i = r.size(); i-- > 0;) {
    const double v_next = i + 1 < r.size() ? v[i + 1] : bootstrap;
    next = r[i] + g * v_next - v[i] + g * l * next;
    a[i] = next;
  }
  return a;
}

TEST(ChunkRewardsTest, ReturnInvarianceHoldsOnRandomSchedules) {
  Rng rng(1);
  for (int trial = 0; trial < 200; ++trial) {
    const double gamma = 0.9 + 0.1 * rng.Uniform();
    const RandomEpisode e = MakeEpisode(&rng, 1 + static_cast<int>(rng.UniformInt(30)), 16);
    const std::vector<double> r = ChunkRewards(e.step_rewards, e.horizons, gamma);
    double chunk_sum = 0.0, step_sum = 0.0;
    int t = 0;
    for (size_t k = 0; k < r.size(); ++k) {
      chunk_sum += std::pow(gamma, t) * r[k];
      t += e.horizons[k];
    }
    for (size_t s = 0; s < e.step_rewards.size(); ++s)
      step_sum += std::pow(gamma, s) * e.step_rewards[s];
    ASSERT_NEAR(chunk_sum, step_sum, 1e-12) << "trial " << trial;
  }
}

TEST(StepDiscountedGaeTest, UnitHorizonsGiveOrdinaryStepGae) {
  Rng rng(2);
  for (bool terminated : {false, true}) {
    const int n = 25;
    ChunkSegment s;
    std::vector<double> r, v;
    for (int i = 0; i < n; ++i) {
      r.push_back(rng.Normal());
      v.push_back(rng.Uniform());
    }
    s.chunk_rewards = r;
    s.horizons.assign(n, 1);
    s.values = v;
    s.bootstrap_value = 0.7;
    s.terminated = terminated;
    const GaeResult g = StepDiscountedGae(s, 0.97, 0.9);
    const std::vector<double> want = TextbookGae(r, v, terminated ? 0.0 : 0.7, 0.97, 0.9);
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(g.advantages[i], want[i], 1e-12);
      EXPECT_NEAR(g.returns[i], v[i] + want[i], 1e-12);
    }
  }
}

TEST(StepDiscountedGaeTest, ConstantHorizonIsSmdpGaeWithDiscountGammaToTheC) {
  Rng rng(3);
  for (int c : {2, 6, 16}) {
    const int k = 12;
    const double gamma = 0.99, lambda = 0.95;
    ChunkSegment s;
    for (int i = 0; i < k; ++i) {
      s.chunk_rewards.push_back(rng.Normal());
      s.values.push_back(rng.Uniform());
    }
    s.horizons.assign(k, c);
    s.bootstrap_value = 0.3;
    const GaeResult g = StepDiscountedGae(s, gamma, lambda);
    const std::vector<double> want =
        TextbookGae(s.chunk_rewards, s.values, 0.3, std::pow(gamma, c), std::pow(lambda, c));
    for (int i = 0; i < k; ++i) EXPECT_NEAR(g.advantages[i], want[i], 1e-12) << "c=" << c;
  }
}

TEST(StepDiscountedGaeTest, LambdaOneGivesMonteCarloAdvantage) {
  Rng rng(4);
  for (bool terminated : {true, false}) {
    const double gamma = 0.98;
    const RandomEpisode e = MakeEpisode(&rng, 15, 8);
    ChunkSegment s;
    s.chunk_rewards = ChunkRewards(e.step_rewards, e.horizons, gamma);
    s.horizons = e.horizons;
    for (size_t i = 0; i < e.horizons.size(); ++i) s.values.push_back(rng.Uniform());
    s.bootstrap_value = 0.4;
    s.terminated = terminated;
    const GaeResult g = StepDiscountedGae(s, gamma, 1.0);
    // Monte-Carlo return from each chunk start, bootstrapped after truncation.
    const int total = static_cast<int>(e.step_rewards.size());
    int t = 0;
    for (size_t k = 0; k < e.horizons.size(); ++k) {
      double mc = 0.0;
      for (int u = t; u < total; ++u) mc += std::pow(gamma, u - t) * e.step_rewards[u];
      if (!terminated) mc += std::pow(gamma, total - t) * 0.4;
      EXPECT_NEAR(g.advantages[k], mc - s.values[k], 1e-12) << "chunk " << k;
      EXPECT_NEAR(g.returns[k], mc, 1e-12);
      t += e.horizons[k];
    }
  }
}

TEST(StepDiscountedGaeTest, TerminationDropsBootstrapOnlyThere) {
  ChunkSegment s;
  s.chunk_rewards = {0.0, 1.0};
  s.horizons = {3, 2};
  s.values = {0.5, 0.6};
  s.bootstrap_value = 0.9;
  s.terminated = true;
  const GaeResult term = StepDiscountedGae(s, 0.9, 0.8);
  s.terminated = false;
  const GaeResult trunc = StepDiscountedGae(s, 0.9, 0.8);
  EXPECT_NEAR(term.deltas[1], 1.0 - 0.6, 1e-12);
  EXPECT_NEAR(trunc.deltas[1], 1.0 + 0.81 * 0.9 - 0.6, 1e-12);
  EXPECT_NEAR(term.deltas[0], trunc.deltas[0], 1e-12);  // same interior bootstrap
  EXPECT_NEAR(term.deltas[0], 0.0 + std::pow(0.9, 3) * 0.6 - 0.5, 1e-12);
  EXPECT_NEAR(term.advantages[0], term.deltas[0] + std::pow(0.72, 3) * term.deltas[1], 1e-12);
}

}  // namespace
}  // namespace dehp
