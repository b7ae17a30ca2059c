#include "learner/dehp_learner.h"

#include <cmath>
#include <vector>

#include "gtest/gtest.h"

namespace dehp {
namespace {

constexpr int kObs = 3, kAct = 2, kH = 4;

std::unique_ptr<DehpLearner> MakeLearner(uint64_t seed) {
  LearnerSpec spec;
  spec.obs_dim = kObs;
  spec.action_dim = kAct;
  spec.horizon = kH;
  spec.head.add_hidden_dims(32);
  spec.critic.add_hidden_dims(32);
  spec.critic.set_atoms(51);
  spec.ppo.set_minibatch_size(64);
  spec.ppo.set_epochs(2);
  spec.ppo.set_critic_learning_rate(3e-3);
  spec.ppo.set_gamma(0.9);
  spec.seed = seed;
  auto norm = diffusion::MinMaxNormalizer::Create({-1, -1, -1}, {1, 1, 1});
  EXPECT_TRUE(norm.ok());
  auto l = DehpLearner::Create(spec, *norm);
  EXPECT_TRUE(l.ok()) << l.status();
  return std::move(*l);
}

// Env e runs one 3-chunk episode per batch. Env 0 ends terminated with reward
// 1 in its last chunk; env 1 is truncated without reward.
std::vector<ChunkTransition> MakeBatch(Rng* rng) {
  std::vector<ChunkTransition> out;
  for (int env = 0; env < 2; ++env) {
    for (int k = 0; k < 3; ++k) {
      ChunkTransition c;
      c.env = env;
      c.chunk_index = k;
      c.obs = {env == 0 ? 0.5f : -0.5f, static_cast<float>(k) / 3, 0.0f};
      c.next_obs = {c.obs[0], static_cast<float>(k + 1) / 3, 0.0f};
      // Env 1 is cut by the time limit right where env 0's successful last
      // decision starts: only a bootstrap from V(next_obs) gives it value.
      if (env == 1 && k == 2) c.next_obs = {0.5f, 2.0f / 3, 0.0f};
      for (int i = 0; i < kH * kAct; ++i) c.chunk_n.push_back(static_cast<float>(rng->Normal()));
      c.h = 1 + static_cast<int>(rng->UniformInt(kH));
      c.executed = c.h;
      c.logp = std::log(1.0 / kH);
      c.reward = (env == 0 && k == 2) ? 1.0 : 0.0;
      c.terminated = env == 0 && k == 2;
      c.truncated = env == 1 && k == 2;
      out.push_back(c);
    }
  }
  return out;
}

TEST(DehpLearnerTest, CriticLearnsSuccessAndFailureValues) {
  auto learner = MakeLearner(3);
  Rng rng(1, 0);
  for (int it = 0; it < 300; ++it) learner->Learn(MakeBatch(&rng));
  // V at env 0's last decision approaches 1 (terminal success, no
  // bootstrap); env 1 earns no reward, so its last state has value only
  // through the truncation bootstrap (were truncation treated as terminal it
  // would go to 0), and its first state one discount further away.
  nn::MatrixF obs(3, kObs), n, logits;
  obs << 0.5f, 2.0f / 3, 0.0f, -0.5f, 2.0f / 3, 0.0f, -0.5f, 0.0f, 0.0f;
  learner->NormalizeObs(obs, &n);
  learner->critic().Forward(n, &logits, nullptr);
  const std::vector<double> v = learner->critic().Values(logits);
  EXPECT_GT(v[0], 0.65);
  EXPECT_GT(v[1], 0.3);
  EXPECT_LT(v[2], v[1]);
}

TEST(DehpLearnerTest, SaveRestoreContinuesIdentically) {
  auto a = MakeLearner(5);
  Rng rng_a(2, 0);
  for (int it = 0; it < 4; ++it) a->Learn(MakeBatch(&rng_a));
  v1::LearnerCheckpoint ckpt;
  a->Save(&ckpt);
  auto b = MakeLearner(99);  // different init: Restore must overwrite it all
  ASSERT_TRUE(b->Restore(ckpt, "test").ok());
  Rng rng_b = rng_a;
  for (int it = 0; it < 3; ++it) {
    a->Learn(MakeBatch(&rng_a));
    b->Learn(MakeBatch(&rng_b));
  }
  const auto& pa = a->head().parameters();
  const auto& pb = b->head().parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_EQ(pa[i]->value, pb[i]->value) << pa[i]->name;
  EXPECT_EQ(a->iteration(), b->iteration());
}

TEST(DehpLearnerTest, RestoreRejectsMismatchedCheckpointWithoutChangingState) {
  auto a = MakeLearner(5);
  v1::LearnerCheckpoint ckpt;
  a->Save(&ckpt);
  ckpt.mutable_shape()->set_horizon(kH + 1);
  auto b = MakeLearner(6);
  const nn::MatrixF before = b->head().parameters()[0]->value;
  const absl::Status s = b->Restore(ckpt, "ckpt-x");
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("ckpt-x"), std::string::npos);
  EXPECT_EQ(b->head().parameters()[0]->value, before);
  v1::LearnerCheckpoint truncated;
  a->Save(&truncated);
  truncated.mutable_head(0)->mutable_data()->RemoveLast();
  EXPECT_FALSE(b->Restore(truncated, "ckpt-y").ok());
  EXPECT_EQ(b->head().parameters()[0]->value, before);
}

}  // namespace
}  // namespace dehp
