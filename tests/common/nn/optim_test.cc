// AdamW, the cosine schedule, EMA and gradient clipping against their
// defining formulas.
#include <cmath>

#include "common/nn/adamw.h"
#include "common/nn/ema.h"
#include "common/nn/lr_schedule.h"
#include "gtest/gtest.h"

namespace dehp::nn {
namespace {

TEST(AdamWTest, TwoStepsMatchTorchFormula) {
  Parameter<double> p;
  p.Resize(1, 2);
  p.value << 1.0, -2.0;
  AdamWOptions opt;
  opt.weight_decay = 0.1;
  AdamW<double> adam({&p}, opt);
  const double lr = 0.01;
  const double g1[2] = {0.5, -0.25}, g2[2] = {-1.0, 2.0};
  double ref[2] = {1.0, -2.0}, m[2] = {0, 0}, v[2] = {0, 0};
  for (int step = 1; step <= 2; ++step) {
    const double* g = step == 1 ? g1 : g2;
    p.grad << g[0], g[1];
    adam.Step(lr);
    for (int i = 0; i < 2; ++i) {
      ref[i] *= 1 - lr * 0.1;
      m[i] = 0.9 * m[i] + 0.1 * g[i];
      v[i] = 0.999 * v[i] + 0.001 * g[i] * g[i];
      const double mhat = m[i] / (1 - std::pow(0.9, step));
      const double vhat = v[i] / (1 - std::pow(0.999, step));
      ref[i] -= lr * mhat / (std::sqrt(vhat) + 1e-8);
    }
  }
  EXPECT_NEAR(p.value(0, 0), ref[0], 1e-12);
  EXPECT_NEAR(p.value(0, 1), ref[1], 1e-12);
  EXPECT_EQ(adam.step_count(), 2);
}

TEST(CosineScheduleTest, WarmsUpLinearlyThenDecaysToMin) {
  CosineSchedule s{1e-3, 1e-5, 10, 110};
  EXPECT_DOUBLE_EQ(s.At(0), 1e-4);
  EXPECT_DOUBLE_EQ(s.At(9), 1e-3);
  EXPECT_DOUBLE_EQ(s.At(10), 1e-3);
  EXPECT_NEAR(s.At(60), 1e-5 + 0.5 * (1e-3 - 1e-5), 1e-15);
  EXPECT_DOUBLE_EQ(s.At(110), 1e-5);
  EXPECT_DOUBLE_EQ(s.At(500), 1e-5);
  for (int i = 11; i < 110; ++i) EXPECT_LE(s.At(i), s.At(i - 1));
}

TEST(EmaTest, TracksExponentialAverage) {
  Parameter<float> p;
  p.Resize(1, 1);
  p.value << 1.0f;
  Ema<float> ema({&p}, 0.9);
  p.value << 2.0f;
  ema.Update({&p});
  EXPECT_FLOAT_EQ(ema.shadow()[0](0, 0), 0.9f * 1.0f + 0.1f * 2.0f);
  Parameter<float> q;
  q.Resize(1, 1);
  ema.CopyTo({&q});
  EXPECT_FLOAT_EQ(q.value(0, 0), 1.1f);
}

TEST(ClipGradNormTest, ScalesOnlyWhenAboveMax) {
  Parameter<double> a, b;
  a.Resize(1, 1);
  b.Resize(1, 1);
  a.grad << 3.0;
  b.grad << 4.0;
  EXPECT_DOUBLE_EQ(ClipGradNorm<double>({&a, &b}, 10.0), 5.0);
  EXPECT_DOUBLE_EQ(a.grad(0, 0), 3.0);
  EXPECT_DOUBLE_EQ(ClipGradNorm<double>({&a, &b}, 1.0), 5.0);
  EXPECT_NEAR(std::hypot(a.grad(0, 0), b.grad(0, 0)), 1.0, 1e-6);
}

}  // namespace
}  // namespace dehp::nn
