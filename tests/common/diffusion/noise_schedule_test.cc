#include "common/diffusion/noise_schedule.h"

#include <cmath>

#include "gtest/gtest.h"

namespace dehp::diffusion {
namespace {

TEST(NoiseScheduleTest, CosineScheduleMatchesClosedForm) {
  const NoiseSchedule s = NoiseSchedule::Cosine(100);
  ASSERT_EQ(s.betas.size(), 100u);
  auto f = [](double i) {
    const double c = std::cos((i / 100.0 + 0.008) / 1.008 * M_PI / 2);
    return c * c;
  };
  // Before clipping, abar_t = f(t + 1) / f(0).
  for (int t : {0, 1, 50, 98}) EXPECT_NEAR(s.alphas_cumprod[t], f(t + 1) / f(0), 1e-12) << t;
  // The last beta is clipped to 0.999 (f(100) is ~0).
  EXPECT_DOUBLE_EQ(s.betas[99], 0.999);
  for (int t = 1; t < 100; ++t) EXPECT_LT(s.alphas_cumprod[t], s.alphas_cumprod[t - 1]);
  EXPECT_DOUBLE_EQ(s.alphas_cumprod_prev[0], 1.0);
  EXPECT_DOUBLE_EQ(s.alphas_cumprod_prev[10], s.alphas_cumprod[9]);
}

TEST(NoiseScheduleTest, DdimTimestepsForFiveOfHundred) {
  const NoiseSchedule s = NoiseSchedule::Cosine(100);
  EXPECT_EQ(s.DdimTimesteps(5), (std::vector<int>{80, 60, 40, 20, 0}));
  EXPECT_EQ(s.DdimTimesteps(1), (std::vector<int>{0}));
  EXPECT_EQ(s.DdimTimesteps(10).front(), 90);
}

}  // namespace
}  // namespace dehp::diffusion
