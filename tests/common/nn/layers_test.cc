// Every layer's backward against central finite differences (double), and
// forward values against closed forms.
#include <cmath>

#include "common/nn/layer_norm.h"
#include "common/nn/linear.h"
#include "common/nn/mish.h"
#include "common/nn/mlp.h"
#include "common/nn/residual_mlp.h"
#include "common/nn/time_embedding.h"
#include "gtest/gtest.h"
#include "tests/common/nn/gradient_check.h"

namespace dehp::nn {
namespace {

constexpr double kTol = 1e-6;

// Loss = sum(y * probe) makes dL/dy = probe, a random direction.
double Dot(const MatrixD& a, const MatrixD& b) { return (a.array() * b.array()).sum(); }

void FillParams(const ParameterList<double>& params, Rng* rng) {
  for (Parameter<double>* p : params)
    p->value = RandomMatrix(p->value.rows(), p->value.cols(), rng, 0.5);
}

// Checks d loss / d param for every parameter, given a forward+backward pair.
void CheckParams(const ParameterList<double>& params, const std::function<double()>& loss,
                 const std::function<void()>& backward) {
  ZeroGrads(params);
  backward();
  for (Parameter<double>* p : params) {
    const MatrixD analytic = p->grad;
    EXPECT_LT(MaxGradientError(&p->value, analytic, loss), kTol) << p->name;
  }
}

TEST(LinearTest, ForwardIsXWTransposePlusBias) {
  Linear<double> l(3, 2, "l.");
  l.weight().value << 1, 2, 3, 4, 5, 6;
  l.bias().value << 0.5, -1;
  MatrixD x(1, 3);
  x << 1, 0, -1;
  MatrixD y;
  l.Forward(x, &y);
  EXPECT_DOUBLE_EQ(y(0, 0), 1 - 3 + 0.5);
  EXPECT_DOUBLE_EQ(y(0, 1), 4 - 6 - 1);
  EXPECT_EQ(l.weight().name, "l.weight");
  EXPECT_EQ(l.bias().shape, (std::vector<int64_t>{2}));
}

TEST(LinearTest, BackwardMatchesFiniteDifferences) {
  Rng rng(1);
  Linear<double> l(5, 4, "");
  ParameterList<double> params;
  l.AppendParameters(&params);
  FillParams(params, &rng);
  MatrixD x = RandomMatrix(3, 5, &rng);
  const MatrixD probe = RandomMatrix(3, 4, &rng);
  auto loss = [&] {
    MatrixD y;
    l.Forward(x, &y);
    return Dot(y, probe);
  };
  MatrixD dx;
  CheckParams(params, loss, [&] { l.Backward(x, probe, &dx); });
  EXPECT_LT(MaxGradientError(&x, dx, loss), kTol);
}

TEST(MishTest, MatchesTanhSoftplusIncludingTails) {
  MatrixD x(1, 7);
  x << -100, -20, -1, 0, 0.5, 19.9, 40;
  MatrixD y;
  MishForward(x, &y);
  for (int i = 0; i < x.cols(); ++i) {
    const double v = x(0, i);
    EXPECT_NEAR(y(0, i), v * std::tanh(std::log1p(std::exp(v))),
                1e-12 * std::max(1.0, std::abs(v)));
  }
  MatrixF xf = x.cast<float>(), yf;
  MishForward(xf, &yf);
  EXPECT_TRUE(yf.allFinite());
  EXPECT_FLOAT_EQ(yf(0, 6), 40.0f);
}

TEST(MishTest, BackwardMatchesFiniteDifferences) {
  Rng rng(2);
  MatrixD x = RandomMatrix(4, 6, &rng, 3.0);
  const MatrixD probe = RandomMatrix(4, 6, &rng);
  auto loss = [&] {
    MatrixD y;
    MishForward(x, &y);
    return Dot(y, probe);
  };
  MatrixD dx;
  MishBackward(x, probe, &dx);
  EXPECT_LT(MaxGradientError(&x, dx, loss), kTol);
}

TEST(LayerNormTest, NormalisesRowsWithEpsilon) {
  LayerNorm<double> ln(4, "n.", 1e-6);
  MatrixD x(1, 4);
  x << 1, 2, 3, 4;
  MatrixD y;
  ln.Forward(x, &y);
  const double var = 1.25;  // biased variance of 1..4
  EXPECT_NEAR(y(0, 0), (1 - 2.5) / std::sqrt(var + 1e-6), 1e-12);
  EXPECT_NEAR(y.row(0).sum(), 0.0, 1e-12);
}

TEST(LayerNormTest, BackwardMatchesFiniteDifferences) {
  Rng rng(3);
  LayerNorm<double> ln(6, "");
  ParameterList<double> params;
  ln.AppendParameters(&params);
  FillParams(params, &rng);
  MatrixD x = RandomMatrix(3, 6, &rng, 2.0);
  const MatrixD probe = RandomMatrix(3, 6, &rng);
  auto loss = [&] {
    MatrixD y;
    ln.Forward(x, &y);
    return Dot(y, probe);
  };
  MatrixD dx;
  CheckParams(params, loss, [&] { ln.Backward(x, probe, &dx); });
  EXPECT_LT(MaxGradientError(&x, dx, loss), kTol);
}

TEST(SinusoidalEmbeddingTest, SinFirstWithDppoFrequencies) {
  MatrixD e;
  SinusoidalEmbedding<double>({0.0, 80.0}, 16, &e);
  ASSERT_EQ(e.cols(), 16);
  EXPECT_DOUBLE_EQ(e(0, 0), 0.0);                          // sin(0)
  EXPECT_DOUBLE_EQ(e(0, 8), 1.0);                          // cos(0)
  const double f7 = std::exp(-7 * std::log(10000.0) / 7);  // last frequency is 1e-4
  EXPECT_NEAR(e(1, 7), std::sin(80.0 * f7), 1e-15);
  EXPECT_NEAR(e(1, 15), std::cos(80.0 * f7), 1e-15);
  EXPECT_NEAR(e(1, 0), std::sin(80.0), 1e-15);
}

TEST(TimeEmbeddingTest, BackwardMatchesFiniteDifferences) {
  Rng rng(4);
  TimeEmbedding<double> te(8, "network.time_embedding.");
  ParameterList<double> params;
  te.AppendParameters(&params);
  EXPECT_EQ(params[0]->name, "network.time_embedding.1.weight");
  EXPECT_EQ(params[2]->name, "network.time_embedding.3.weight");
  FillParams(params, &rng);
  const std::vector<double> t = {0, 17, 99};
  const MatrixD probe = RandomMatrix(3, 8, &rng);
  TimeEmbedding<double>::Cache cache;
  auto loss = [&] {
    MatrixD y;
    te.Forward(t, &y, &cache);
    return Dot(y, probe);
  };
  CheckParams(params, loss, [&] {
    loss();
    te.Backward(cache, probe);
  });
}

TEST(MlpTest, BackwardMatchesFiniteDifferences) {
  Rng rng(5);
  Mlp<double> mlp({5, 7, 6, 3}, [](int i) { return "m." + std::to_string(i) + "."; });
  ParameterList<double> params;
  mlp.AppendParameters(&params);
  FillParams(params, &rng);
  MatrixD x = RandomMatrix(4, 5, &rng);
  const MatrixD probe = RandomMatrix(4, 3, &rng);
  Mlp<double>::Cache cache;
  auto loss = [&] {
    MatrixD y;
    mlp.Forward(x, &y, &cache);
    return Dot(y, probe);
  };
  MatrixD dx;
  CheckParams(params, loss, [&] {
    loss();
    mlp.Backward(cache, probe, &dx);
  });
  loss();
  mlp.Backward(cache, probe, &dx);
  EXPECT_LT(MaxGradientError(&x, dx, loss), kTol);
}

class ResidualMlpTest : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(ResidualMlpTest, BackwardMatchesFiniteDifferences) {
  const auto [depth, layernorm] = GetParam();
  Rng rng(6 + depth);
  ResidualMlp<double> mlp(5, std::vector<int>(depth, 6), 4, layernorm, "network.mlp_mean.");
  EXPECT_EQ(mlp.num_blocks(), (depth - 1) / 2);
  ParameterList<double> params;
  mlp.AppendParameters(&params);
  FillParams(params, &rng);
  MatrixD x = RandomMatrix(3, 5, &rng);
  const MatrixD probe = RandomMatrix(3, 4, &rng);
  ResidualMlp<double>::Cache cache;
  auto loss = [&] {
    MatrixD y;
    mlp.Forward(x, &y, &cache);
    return Dot(y, probe);
  };
  MatrixD dx;
  CheckParams(params, loss, [&] {
    loss();
    mlp.Backward(cache, probe, &dx);
  });
  loss();
  mlp.Backward(cache, probe, &dx);
  EXPECT_LT(MaxGradientError(&x, dx, loss), kTol);
}

INSTANTIATE_TEST_SUITE_P(DepthAndNorm, ResidualMlpTest,
                         ::testing::Values(std::make_tuple(1, false), std::make_tuple(3, false),
                                           std::make_tuple(3, true), std::make_tuple(7, true)));

TEST(ResidualMlpTest, ParameterNamesFollowDppo) {
  ResidualMlp<float> mlp(10, {8, 8, 8, 8, 8}, 4, true, "network.mlp_mean.");
  ParameterList<float> params;
  mlp.AppendParameters(&params);
  std::vector<std::string> names;
  for (auto* p : params) names.push_back(p->name);
  EXPECT_EQ(names.front(), "network.mlp_mean.layers.0.weight");
  EXPECT_NE(std::find(names.begin(), names.end(), "network.mlp_mean.layers.2.norm2.bias"),
            names.end());
  EXPECT_EQ(names.back(), "network.mlp_mean.layers.3.bias");
}

}  // namespace
}  // namespace dehp::nn
