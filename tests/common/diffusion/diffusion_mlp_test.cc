// The full DiffusionMLP backward against finite differences (double), the
// DPPO parameter layout, and config validation.
#include "common/diffusion/diffusion_mlp.h"

#include "gtest/gtest.h"
#include "tests/common/nn/gradient_check.h"

namespace dehp::diffusion {
namespace {

v1::DiffusionMlpConfig SmallConfig(bool cond, bool layernorm, int depth) {
  v1::DiffusionMlpConfig c;
  *c.mutable_shape() = ToProto(ChunkShape{3, 2, 3});
  c.set_time_dim(8);
  for (int i = 0; i < depth; ++i) c.add_mlp_dims(10);
  if (cond) {
    c.add_cond_mlp_dims(7);
    c.add_cond_mlp_dims(4);
  }
  c.set_use_layernorm(layernorm);
  return c;
}

class DiffusionMlpGradientTest : public ::testing::TestWithParam<std::tuple<bool, bool, int>> {};

TEST_P(DiffusionMlpGradientTest, EveryParameterMatchesFiniteDifferences) {
  const auto [cond, layernorm, depth] = GetParam();
  absl::StatusOr<std::unique_ptr<DiffusionMlp<double>>> model =
      DiffusionMlp<double>::Create(SmallConfig(cond, layernorm, depth));
  ASSERT_TRUE(model.ok()) << model.status();
  DiffusionMlp<double>& m = **model;
  Rng rng(11);
  m.InitializeDefault(&rng);
  for (nn::Parameter<double>* p : m.parameters()) {
    if (p->shape.size() == 1) p->value += nn::RandomMatrix(1, p->value.cols(), &rng, 0.1);
  }
  const nn::MatrixD x = nn::RandomMatrix(4, m.chunk_dim(), &rng);
  const nn::MatrixD obs = nn::RandomMatrix(4, 3, &rng);
  const nn::MatrixD target = nn::RandomMatrix(4, m.chunk_dim(), &rng);
  const std::vector<double> t = {0, 5, 50, 99};
  DiffusionMlp<double>::Cache cache;
  // loss = mean squared error against a fixed target, as in training
  auto loss = [&] {
    nn::MatrixD eps;
    m.Forward(x, t, obs, &eps, &cache);
    return (eps - target).squaredNorm() / eps.size();
  };
  nn::ZeroGrads(m.parameters());
  nn::MatrixD eps;
  m.Forward(x, t, obs, &eps, &cache);
  m.Backward(cache, 2.0 * (eps - target) / static_cast<double>(eps.size()));
  for (nn::Parameter<double>* p : m.parameters()) {
    const nn::MatrixD analytic = p->grad;
    EXPECT_LT(nn::MaxGradientError(&p->value, analytic, loss), 1e-6) << p->name;
  }
}

INSTANTIATE_TEST_SUITE_P(Architectures, DiffusionMlpGradientTest,
                         ::testing::Values(std::make_tuple(true, false, 3),
                                           std::make_tuple(false, false, 3),
                                           std::make_tuple(true, true, 5),
                                           std::make_tuple(false, true, 1)));

TEST(DiffusionMlpTest, ParametersUseDppoNamesAndShapes) {
  v1::DiffusionMlpConfig c = SmallConfig(true, false, 3);
  auto model = DiffusionMlp<float>::Create(c);
  ASSERT_TRUE(model.ok());
  const DiffusionMlp<float>& m = **model;
  EXPECT_EQ(m.input_dim(), 6 + 8 + 4);
  const nn::Parameter<float>* w0 = m.FindParameter("network.mlp_mean.layers.0.weight");
  ASSERT_NE(w0, nullptr);
  EXPECT_EQ(w0->shape, (std::vector<int64_t>{10, 18}));
  EXPECT_NE(m.FindParameter("network.cond_mlp.moduleList.1.linear_1.bias"), nullptr);
  EXPECT_NE(m.FindParameter("network.time_embedding.3.weight"), nullptr);
  EXPECT_NE(m.FindParameter("network.mlp_mean.layers.2.weight"), nullptr);
  EXPECT_EQ(m.parameters().front()->name, "network.time_embedding.1.weight");
}

TEST(DiffusionMlpTest, RejectsInvalidConfigsNamingTheField) {
  v1::DiffusionMlpConfig c = SmallConfig(true, false, 3);
  c.mutable_shape()->set_obs_dim(0);
  absl::Status s = DiffusionMlp<float>::Create(c).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("obs_dim"), absl::string_view::npos) << s;
  c = SmallConfig(true, false, 2);
  EXPECT_NE(DiffusionMlp<float>::Create(c).status().message().find("mlp_dims"),
            absl::string_view::npos);
  c = SmallConfig(true, false, 3);
  c.set_time_dim(7);
  EXPECT_NE(DiffusionMlp<float>::Create(c).status().message().find("time_dim"),
            absl::string_view::npos);
  c = SmallConfig(true, false, 3);
  c.set_mlp_dims(1, 20);
  EXPECT_FALSE(DiffusionMlp<float>::Create(c).ok());
  EXPECT_EQ((*DiffusionMlp<float>::Create(SmallConfig(true, false, 3)))->config().denoising_steps(),
            100);
}

}  // namespace
}  // namespace dehp::diffusion
