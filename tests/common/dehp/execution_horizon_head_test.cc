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
  nn::MatrixF obs(1, 2), chunk(1, 3), in;
  obs << 1, 2;
  chunk << 3, 4, 5;
  ExecutionHorizonHead<float>::MakeInput(obs, chunk, &in);
  nn::MatrixF want(1, 5);
  want << 1, 2, 3, 4, 5;
  EXPECT_EQ(in, want);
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
