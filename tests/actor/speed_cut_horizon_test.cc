// The speed-profile cut on hand-made chunks: it finds a planted slow point,
// respects min_h and the fraction, runs the whole chunk when the motion never
// slows, and reads the unnormalised Δposition of a batch of normalised chunks.
#include "actor/speed_cut_horizon.h"

#include <vector>

#include "gtest/gtest.h"

namespace dehp::actor {
namespace {

// H = 8 rows of (dx, dy, dz, gripper) with the given speeds along x.
nn::MatrixF Chunk(const std::vector<float>& speeds) {
  nn::MatrixF c = nn::MatrixF::Zero(static_cast<int>(speeds.size()), 4);
  for (size_t i = 0; i < speeds.size(); ++i) {
    c(i, 0) = speeds[i];
    c(i, 3) = 1.0f;  // the gripper column is not motion
  }
  return c;
}

TEST(SpeedCutTest, FindsThePlantedSlowPoint) {
  // Slow at step 4 (0-based): executing 5 actions ends there.
  EXPECT_EQ(SpeedCut(Chunk({1, 1, 0.9f, 0.5f, 0.1f, 0.6f, 1, 1}), 3, 0.3, 1), 5);
}

TEST(SpeedCutTest, RunsTheWholeChunkWithoutASlowPoint) {
  EXPECT_EQ(SpeedCut(Chunk({1, 1, 1, 1, 1, 1, 1, 1}), 3, 0.3, 1), 8);
  // a dip to 50% of the peak is not slow at fraction 0.3, but is at 0.6
  const nn::MatrixF dip = Chunk({1, 1, 0.5f, 1, 1, 1, 1, 1});
  EXPECT_EQ(SpeedCut(dip, 3, 0.3, 1), 8);
  EXPECT_EQ(SpeedCut(dip, 3, 0.6, 1), 3);
}

TEST(SpeedCutTest, RespectsMinH) {
  const nn::MatrixF c = Chunk({0.05f, 1, 1, 0.1f, 1, 1, 1, 1});
  EXPECT_EQ(SpeedCut(c, 3, 0.3, 1), 1);  // the first step is already slow
  EXPECT_EQ(SpeedCut(c, 3, 0.3, 2), 4);  // the next slow point
}

TEST(SpeedCutTest, UsesOnlyThePositionColumns) {
  nn::MatrixF c = Chunk({1, 1, 1, 0.1f, 1, 1, 1, 1});
  for (int i = 0; i < 8; ++i)
    c(i, 3) = i == 3 ? 5.0f : 0.0f;  // a big gripper move at the slow step
  EXPECT_EQ(SpeedCut(c, 3, 0.3, 1), 4);
}

TEST(SpeedCutHorizonTest, UnnormalisesEachChunkOfTheBatch) {
  // Actions in [-2, 2] per dim, normalised to [-1, 1]: raw = 2 * normalised.
  absl::StatusOr<diffusion::MinMaxNormalizer> norm =
      diffusion::MinMaxNormalizer::Create({-2, -2, -2, -2}, {2, 2, 2, 2});
  ASSERT_TRUE(norm.ok());
  SpeedCutHorizon strategy(&*norm, 8, 3, 0.3, 1);
  const nn::MatrixF a = Chunk({0.5f, 0.5f, 0.05f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f});
  const nn::MatrixF b = Chunk({0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f});
  nn::MatrixF chunk_n(2, 32);
  for (int i = 0; i < 8; ++i) {
    for (int d = 0; d < 4; ++d) {
      chunk_n(0, i * 4 + d) = a(i, d);
      chunk_n(1, i * 4 + d) = b(i, d);
    }
  }
  std::vector<int> h;
  std::vector<double> logp;
  strategy.Choose(nn::MatrixF::Zero(2, 1), chunk_n, {nullptr, nullptr}, &h, &logp);
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h[0], 3);
  EXPECT_EQ(h[1], 8);
  EXPECT_EQ(logp, std::vector<double>(2, 0.0));
}

}  // namespace
}  // namespace dehp::actor
