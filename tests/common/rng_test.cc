#include "common/rng.h"

#include <cmath>

#include "gtest/gtest.h"

namespace dehp {
namespace {

TEST(RngTest, SameSeedAndStreamGiveSameSequence) {
  Rng a(7, 3), b(7, 3), c(7, 4), d(8, 3);
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.NextU64();
    EXPECT_EQ(x, b.NextU64());
    EXPECT_NE(x, c.NextU64());
    EXPECT_NE(x, d.NextU64());
  }
}

TEST(RngTest, KnownFirstDrawsArePinned) {
  // Pinned so that a change to the generator (which would silently change
  // every seeded experiment) fails loudly.
  Rng r(1, 0);
  EXPECT_EQ(r.NextU64(), 16329442725299794990ull);
  EXPECT_DOUBLE_EQ(r.Normal(), 0.70889873080895927);
}

TEST(RngTest, NormalHasUnitMomentsAndStateRoundTrips) {
  Rng r(42);
  double sum = 0, sq = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.Normal();
    sum += x;
    sq += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sq / n, 1.0, 0.01);
  r.Normal();  // leave a cached value
  const auto state = r.State();
  Rng copy(0);
  copy.SetState(state);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(copy.Normal(), r.Normal());
}

TEST(RngTest, UniformIntCoversRangeWithoutBias) {
  Rng r(5);
  int counts[3] = {0, 0, 0};
  for (int i = 0; i < 30000; ++i) ++counts[r.UniformInt(3)];
  for (int c : counts) EXPECT_NEAR(c, 10000, 400);
}

}  // namespace
}  // namespace dehp
