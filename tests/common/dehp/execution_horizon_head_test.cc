#include "common/dehp/execution_horizon_head.h"

#include <cmath>

#include "common/dehp/categorical.h"
#include "gtest/gtest.h"

namespace dehp {
namespace {

TEST(ExecutionHorizonHeadTest, StartsExactlyUniformWithEntropyLogH) {
  for (int horizon : {1, 8, 16, 32}) {
    auto head = ExecutionHorizonHead<float>::Create(44, 7 * horizon, horizon, {});
    ASSERT_TRUE(head.ok()) << head.status();
    Rng rng(1);
    (*head)->Initialize(&rng);
    nn::MatrixF input = nn::MatrixF::Random(9, (*head)->input_dim()) * 3.0f;
    nn::MatrixF logits, logp;
    (*head)->Forward(input, &logits, nullptr);
    ASSERT_EQ(logits.cols(), horizon);
    EXPECT_EQ(logits.cwiseAbs().maxCoeff(), 0.0f);  // exactly zero logits
    LogSoftmax(logits, &logp);
    for (int r = 0; r < 9; ++r) {
      for (int i = 0; i < horizon; ++i) EXPECT_FLOAT_EQ(std::exp(logp(r, i)), 1.0f / horizon);
      EXPECT_NEAR(EntropyCategorical(logp, r), std::log(static_cast<double>(horizon)), 1e-6);
    }
  }
}

TEST(ExecutionHorizonHeadTest, MakeInputConcatenatesObsThenChunk) {
  auto head = ExecutionHorizonHead<float>::Create(2, 3, 3, {});
  ASSERT_TRUE(head.ok());
  nn::MatrixF obs(1, 2), chunk(1, 3), in;
  obs << 1, 2;
  chunk << 3, 4, 5;
  (*head)->MakeInput(obs, chunk, &in);
  nn::MatrixF want(1, 5);
  want << 1, 2, 3, 4, 5;
  EXPECT_EQ(in, want);
  EXPECT_TRUE((*head)->sees_chunk());
}

// The ablation "head on state only": the input is the observation, and the
// chunk cannot change pi_len.
TEST(ExecutionHorizonHeadTest, ObsOnlyHeadIgnoresTheChunk) {
  v1::HeadConfig cfg;
  cfg.set_inputs(v1::HeadConfig::OBS_ONLY);
  cfg.add_hidden_dims(16);
  auto head = ExecutionHorizonHead<float>::Create(4, 6 * 3, 6, cfg);
  ASSERT_TRUE(head.ok()) << head.status();
  EXPECT_FALSE((*head)->sees_chunk());
  EXPECT_EQ((*head)->input_dim(), 4);
  Rng rng(3);
  (*head)->Initialize(&rng);
  // make the output layer non-zero so that pi_len depends on its input
  for (nn::Parameter<float>* p : (*head)->parameters()) p->value.setRandom();
  nn::MatrixF obs = nn::MatrixF::Random(2, 4), chunk_a = nn::MatrixF::Random(2, 18),
              chunk_b = nn::MatrixF::Random(2, 18), in_a, in_b, la, lb;
  (*head)->MakeInput(obs, chunk_a, &in_a);
  (*head)->MakeInput(obs, chunk_b, &in_b);
  EXPECT_EQ(in_a, obs);
  (*head)->Forward(in_a, &la, nullptr);
  (*head)->Forward(in_b, &lb, nullptr);
  EXPECT_EQ(la, lb);
  // the paper's head, same seed, does see it
  auto full = ExecutionHorizonHead<float>::Create(4, 6 * 3, 6, {});
  ASSERT_TRUE(full.ok());
  for (nn::Parameter<float>* p : (*full)->parameters()) p->value.setRandom();
  (*full)->MakeInput(obs, chunk_a, &in_a);
  (*full)->MakeInput(obs, chunk_b, &in_b);
  (*full)->Forward(in_a, &la, nullptr);
  (*full)->Forward(in_b, &lb, nullptr);
  EXPECT_GT((la - lb).cwiseAbs().maxCoeff(), 1e-4f);
}

// The ablation "warm start from a fixed h": pi_len starts at
// warm_start_prob on that h for every input, the rest shared equally.
TEST(ExecutionHorizonHeadTest, WarmStartPutsTheProbabilityOnThatHorizon) {
  for (double p : {0.5, 0.9}) {
    v1::HeadConfig cfg;
    cfg.set_warm_start_h(3);
    cfg.set_warm_start_prob(p);
    auto head = ExecutionHorizonHead<float>::Create(5, 8 * 2, 8, cfg);
    ASSERT_TRUE(head.ok()) << head.status();
    Rng rng(1);
    (*head)->Initialize(&rng);
    nn::MatrixF input = nn::MatrixF::Random(4, (*head)->input_dim()) * 3.0f, logits, logp;
    (*head)->Forward(input, &logits, nullptr);
    LogSoftmax(logits, &logp);
    for (int r = 0; r < 4; ++r) {
      for (int i = 0; i < 8; ++i) {
        EXPECT_NEAR(std::exp(logp(r, i)), i == 2 ? p : (1 - p) / 7, 1e-6) << "p " << p;
      }
    }
  }
}

TEST(ExecutionHorizonHeadTest, RejectsBadAblationSettings) {
  v1::HeadConfig cfg;
  cfg.set_warm_start_h(9);  // H = 8
  EXPECT_FALSE(ExecutionHorizonHead<float>::Create(2, 16, 8, cfg).ok());
  cfg.set_warm_start_h(-1);
  EXPECT_FALSE(ExecutionHorizonHead<float>::Create(2, 16, 8, cfg).ok());
  cfg.set_warm_start_h(2);
  cfg.set_warm_start_prob(0.1);  // not above 1/8 + ... : 0.1 < 0.125
  EXPECT_FALSE(ExecutionHorizonHead<float>::Create(2, 16, 8, cfg).ok());
  cfg.set_warm_start_prob(1.0);
  EXPECT_FALSE(ExecutionHorizonHead<float>::Create(2, 16, 8, cfg).ok());
  cfg.set_warm_start_prob(0.5);
  EXPECT_TRUE(ExecutionHorizonHead<float>::Create(2, 16, 8, cfg).ok());
  v1::HeadConfig bad_inputs;
  bad_inputs.set_inputs(static_cast<v1::HeadConfig::Inputs>(7));
  EXPECT_FALSE(ExecutionHorizonHead<float>::Create(2, 16, 8, bad_inputs).ok());
}

TEST(CategoricalTest, SamplingFollowsTheProbabilitiesAndModeIsArgmax) {
  nn::MatrixD logits(1, 3);
  logits << std::log(0.2), std::log(0.5), std::log(0.3);
  nn::MatrixD logp;
  LogSoftmax(logits, &logp);
  Rng rng(3);
  int counts[3] = {0, 0, 0};
  for (int i = 0; i < 30000; ++i) ++counts[SampleCategorical(logp, 0, &rng)];
  EXPECT_NEAR(counts[0] / 30000.0, 0.2, 0.01);
  EXPECT_NEAR(counts[1] / 30000.0, 0.5, 0.01);
  EXPECT_EQ(ModeCategorical(logp, 0), 1);
  EXPECT_NEAR(EntropyCategorical(logp, 0),
              -(0.2 * std::log(0.2) + 0.5 * std::log(0.5) + 0.3 * std::log(0.3)), 1e-12);
}

TEST(CategoricalTest, LogSoftmaxIsStableForLargeLogits) {
  nn::MatrixF logits(1, 2), logp;
  logits << 1000.0f, 0.0f;
  LogSoftmax(logits, &logp);
  EXPECT_TRUE(logp.allFinite());
  EXPECT_NEAR(logp(0, 0), 0.0f, 1e-6);
}

TEST(ExecutionHorizonHeadTest, RejectsBadShapes) {
  EXPECT_FALSE(ExecutionHorizonHead<float>::Create(0, 4, 4, {}).ok());
  v1::HeadConfig cfg;
  cfg.add_hidden_dims(-3);
  EXPECT_FALSE(ExecutionHorizonHead<float>::Create(2, 4, 4, cfg).ok());
}

}  // namespace
}  // namespace dehp
