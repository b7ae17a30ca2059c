#include "common/diffusion/normalizer.h"

#include "gtest/gtest.h"

namespace dehp::diffusion {
namespace {

TEST(MinMaxNormalizerTest, MapsRangeToUnitIntervalAndBack) {
  absl::StatusOr<MinMaxNormalizer> n = MinMaxNormalizer::Create({0.0f, -2.0f}, {10.0f, 2.0f});
  ASSERT_TRUE(n.ok()) << n.status();
  nn::MatrixF x(3, 2);
  x << 0, -2, 10, 2, 5, 0;
  nn::MatrixF y, back;
  n->Normalize(x, &y);
  EXPECT_NEAR(y(0, 0), -1, 1e-6);
  EXPECT_NEAR(y(1, 0), 1, 1e-6);
  EXPECT_NEAR(y(2, 0), 0, 1e-6);
  EXPECT_NEAR(y(2, 1), 0, 1e-6);
  n->Unnormalize(y, &back);
  EXPECT_LT((back - x).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(MinMaxNormalizerTest, ConstantColumnUsesWidenedRange) {
  absl::StatusOr<MinMaxNormalizer> n = MinMaxNormalizer::Create({3.0f}, {3.0f});
  ASSERT_TRUE(n.ok());
  nn::MatrixF x(2, 1), y;
  x << 3, 4;
  n->Normalize(x, &y);
  EXPECT_FLOAT_EQ(y(0, 0), 0.0f);  // [2, 4] -> [-1, 1]
  EXPECT_FLOAT_EQ(y(1, 0), 1.0f);
  EXPECT_TRUE(y.allFinite());
}

TEST(MinMaxNormalizerTest, ChunksNormalisePerActionColumn) {
  absl::StatusOr<MinMaxNormalizer> n = MinMaxNormalizer::Create({0.0f, 0.0f}, {1.0f, 4.0f});
  ASSERT_TRUE(n.ok());
  nn::MatrixF chunk(1, 6), y, back;
  chunk << 1, 4, 0, 0, 0.5, 2;  // H = 3 actions of dim 2
  n->NormalizeChunks(chunk, &y);
  nn::MatrixF want(1, 6);
  want << 1, 1, -1, -1, 0, 0;
  EXPECT_LT((y - want).cwiseAbs().maxCoeff(), 1e-6);
  n->UnnormalizeChunks(y, &back);
  EXPECT_LT((back - chunk).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(MinMaxNormalizerTest, RejectsBadStats) {
  EXPECT_FALSE(MinMaxNormalizer::Create({1.0f}, {0.0f}).ok());
  EXPECT_FALSE(MinMaxNormalizer::Create({0.0f}, {NAN}).ok());
  EXPECT_FALSE(MinMaxNormalizer::Create({0.0f, 1.0f}, {1.0f}).ok());
  EXPECT_FALSE(MinMaxNormalizer::Create({}, {}).ok());
  nn::MatrixF bad(1, 1);
  bad << NAN;
  EXPECT_FALSE(MinMaxNormalizer::FromData(bad).ok());
}

}  // namespace
}  // namespace dehp::diffusion
