// A known-answer check of the whole learning core (head, critic, GAE, PPO)
// on a small semi-MDP whose best schedule is known by construction: far from
// the goal every decision risks failure (replanning is costly, so long h is
// right), close to it every open-loop step risks failure (h = 1 is right).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include "common/dehp/categorical.h"
#include "gtest/gtest.h"
#include "learner/dehp_learner.h"

namespace dehp {
namespace {

constexpr int kH = 8, kObs = 2, kAct = 1;
constexpr int kStart = 24, kNear = 4;

struct Chain {
  // One episode from x = kStart; the position falls by one per env step and
  // x = 0 is success (reward 1). A chunk of h steps fails with probability
  // 0.04 per decision in free space plus 0.25 per open-loop step after the
  // first one taken at x <= kNear.
  static std::vector<float> Obs(int x) {
    return {x / static_cast<float>(kStart), x <= kNear ? 1.0f : 0.0f};
  }
  template <typename Choose>
  static bool Run(Choose choose, Rng* rng, int env, std::vector<ChunkTransition>* out,
                  double gamma) {
    int x = kStart, t = 0, k = 0;
    for (;;) {
      ChunkTransition c;
      c.env = env;
      c.obs = Obs(x);
      c.chunk_n.assign(kH * kAct, 0.0f);
      double logp = 0;
      c.h = choose(c.obs, c.chunk_n, &logp);
      c.logp = logp;
      c.chunk_index = k++;
      c.t_start = t;
      double fail = x > kNear ? 0.04 : 0.0;
      int run = 0;
      bool success = false;
      for (int j = 0; j < c.h; ++j) {
        if (x - j <= kNear && j > 0) fail += 0.25;
        ++run;
        if (x - j - 1 == 0) {
          success = true;
          break;
        }
      }
      x -= run;
      t += run;
      c.executed = run;
      const bool failed = rng->Uniform() < std::min(1.0, fail);
      c.reward = (success && !failed) ? std::pow(gamma, run - 1) : 0.0;
      // A failure is absorbing (no future reward): terminated, not truncated.
      c.terminated = success || failed;
      c.next_obs = Obs(std::max(x, 0));
      if (out) out->push_back(c);
      if (c.terminated) return success && !failed;
    }
  }
};

// head == nullptr: uniform h, unless fixed_h > 0.
double SuccessRate(const ExecutionHorizonHead<float>* head, uint64_t seed, int fixed_h = 0) {
  Rng rng(seed, 1);
  int ok = 0;
  for (int e = 0; e < 2000; ++e) {
    auto choose = [&](const std::vector<float>& obs, const std::vector<float>& chunk,
                      double*) -> int {
      if (fixed_h > 0) return fixed_h;
      if (head == nullptr) return 1 + static_cast<int>(rng.UniformInt(kH));
      nn::MatrixF o = Eigen::Map<const nn::MatrixF>(obs.data(), 1, kObs);
      nn::MatrixF a = Eigen::Map<const nn::MatrixF>(chunk.data(), 1, kH * kAct);
      nn::MatrixF in, logits, logp;
      head->MakeInput(o, a, &in);
      head->Forward(in, &logits, nullptr);
      LogSoftmax(logits, &logp);
      return SampleCategorical(logp, 0, &rng) + 1;
    };
    ok += Chain::Run(choose, &rng, 0, nullptr, 0.99);
  }
  return ok / 2000.0;
}

int GreedyH(const ExecutionHorizonHead<float>& head, int x) {
  const std::vector<float> obs = Chain::Obs(x);
  nn::MatrixF o = Eigen::Map<const nn::MatrixF>(obs.data(), 1, kObs);
  nn::MatrixF a = nn::MatrixF::Zero(1, kH * kAct), in, logits, logp;
  head.MakeInput(o, a, &in);
  head.Forward(in, &logits, nullptr);
  LogSoftmax(logits, &logp);
  return ModeCategorical(logp, 0) + 1;
}

// Trains on the chain with the test's settings (tweak may change them) and
// checks that the known-right schedule was learned.
void TrainAndCheck(const std::function<void(LearnerSpec*)>& tweak, const char* what) {
  LearnerSpec spec;
  spec.obs_dim = kObs;
  spec.action_dim = kAct;
  spec.horizon = kH;
  spec.head.add_hidden_dims(64);
  spec.critic.add_hidden_dims(64);
  spec.ppo.set_gamma(0.99);
  spec.ppo.set_gae_lambda(0.95);
  spec.ppo.set_clip_epsilon(0.2);
  spec.ppo.set_head_learning_rate(3e-3);
  spec.ppo.set_critic_learning_rate(3e-3);
  spec.ppo.set_minibatch_size(256);
  spec.ppo.set_epochs(4);
  spec.ppo.set_critic_warmup_iterations(2);
  spec.seed = 4;
  tweak(&spec);
  // Identity normaliser: the test feeds raw observations to the head.
  auto norm = diffusion::MinMaxNormalizer::Create({-1, -1}, {1, 1});
  ASSERT_TRUE(norm.ok());
  auto learner = DehpLearner::Create(spec, *norm);
  ASSERT_TRUE(learner.ok()) << learner.status();

  const double uniform = SuccessRate(nullptr, 77);
  Rng rng(5, 0);
  nn::MatrixF in, logits, logp;
  for (int it = 0; it < 200; ++it) {
    std::vector<ChunkTransition> batch;
    for (int env = 0; env < 64; ++env) {
      auto choose = [&](const std::vector<float>& obs, const std::vector<float>& chunk,
                        double* lp) -> int {
        nn::MatrixF o = Eigen::Map<const nn::MatrixF>(obs.data(), 1, kObs);
        nn::MatrixF a = Eigen::Map<const nn::MatrixF>(chunk.data(), 1, kH * kAct);
        (*learner)->head().MakeInput(o, a, &in);
        (*learner)->head().Forward(in, &logits, nullptr);
        LogSoftmax(logits, &logp);
        const int k = SampleCategorical(logp, 0, &rng);
        *lp = logp(0, k);
        return k + 1;
      };
      Chain::Run(choose, &rng, env, &batch, 0.99);
    }
    const UpdateStats st = (*learner)->Learn(batch);
    if (std::getenv("KA_DEBUG") && it % 20 == 0) {
      int ok = 0;
      for (const auto& c : batch) ok += c.terminated && c.reward > 0;
      std::string g;
      for (int x : {24, 20, 16, 12, 8, 6, 5, 4, 3, 2, 1})
        g += " " + std::to_string(GreedyH((*learner)->head(), x));
      std::printf("it %d ok %d/64 ev %.3f kl %.4f greedy:%s\n", it, ok, st.explained_variance,
                  st.approx_kl, g.c_str());
    }
  }
  const double learned = SuccessRate(&(*learner)->head(), 77);
  double best_fixed = 0.0;
  for (int h = 1; h <= kH; ++h) best_fixed = std::max(best_fixed, SuccessRate(nullptr, 77, h));
  std::printf(
      "known answer (%s): success uniform %.3f, best fixed h %.3f, learned %.3f; greedy h at "
      "x=24 %d, x=3 %d\n",
      what, uniform, best_fixed, learned, GreedyH((*learner)->head(), kStart),
      GreedyH((*learner)->head(), 3));
  // Uniform h succeeds rarely (about one episode in eight); the known-right
  // schedule (long far away, h = 1 near the goal) about 80% of the time.
  EXPECT_GT(learned, uniform + 0.25);
  // No single h fits both regimes (best: h = 1, about 45%).
  EXPECT_GT(learned, best_fixed + 0.15);
  EXPECT_GE(GreedyH((*learner)->head(), kStart), 5);
  EXPECT_LE(GreedyH((*learner)->head(), 2), 2);
  EXPECT_LE(GreedyH((*learner)->head(), 3), 2);
}

TEST(KnownAnswerTest, LearnsLongHorizonsFarAndShortNearAndBeatsUniform) {
  TrainAndCheck([](LearnerSpec*) {}, "distributional critic");
}

// The ablation's MSE critic (issue 14, item 3) drives the same PPO to the
// same answer: it is a working critic, not a stub.
TEST(KnownAnswerTest, TheMseCriticAblationLearnsItToo) {
  TrainAndCheck([](LearnerSpec* s) { s->critic.set_loss(v1::CriticConfig::MSE); }, "MSE critic");
}

}  // namespace
}  // namespace dehp
