#include "common/dehp/distributional_critic.h"

#include <cmath>

#include "gtest/gtest.h"
#include "tests/common/nn/gradient_check.h"

namespace dehp {
namespace {

TEST(ValueSupportTest, TwoHotSumsToOneAndPreservesClampedExpectation) {
  const ValueSupport s(0.0, 1.0, 201);
  std::vector<double> p(201);
  Rng rng(1);
  for (int i = 0; i < 500; ++i) {
    const double y = -0.5 + 2.0 * rng.Uniform();
    s.TwoHot(y, p.data());
    double sum = 0, mean = 0;
    int nonzero = 0;
    for (int b = 0; b < 201; ++b) {
      sum += p[b];
      mean += p[b] * s.values()[b];
      nonzero += p[b] != 0.0;
      ASSERT_GE(p[b], 0.0);
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_NEAR(mean, std::clamp(y, 0.0, 1.0), 1e-12) << y;
    EXPECT_LE(nonzero, 2);
  }
}

TEST(ValueSupportTest, ExactAtomsAndEndsAreOneHot) {
  const ValueSupport s(0.0, 1.0, 201);
  std::vector<double> p(201);
  for (int atom : {0, 1, 100, 199, 200}) {
    s.TwoHot(s.values()[atom], p.data());
    EXPECT_DOUBLE_EQ(p[atom], 1.0) << atom;
  }
  s.TwoHot(7.0, p.data());
  EXPECT_DOUBLE_EQ(p[200], 1.0);
  s.TwoHot(-7.0, p.data());
  EXPECT_DOUBLE_EQ(p[0], 1.0);
  s.TwoHot(0.0025, p.data());  // halfway between atoms 0 and 1
  EXPECT_NEAR(p[0], 0.5, 1e-9);
  EXPECT_NEAR(p[1], 0.5, 1e-9);
}

TEST(DistributionalCriticTest, ValueIsExpectationAndCrossEntropyGradientChecks) {
  v1::CriticConfig cfg;
  cfg.add_hidden_dims(6);
  cfg.set_atoms(11);
  auto critic = DistributionalCritic<double>::Create(3, cfg);
  ASSERT_TRUE(critic.ok()) << critic.status();
  Rng rng(2);
  (*critic)->Initialize(&rng);
  const nn::MatrixD obs = nn::RandomMatrix(4, 3, &rng);
  nn::MatrixD logits;
  nn::Mlp<double>::Cache cache;
  (*critic)->Forward(obs, &logits, &cache);
  const std::vector<double> v = (*critic)->Values(logits);
  for (double x : v) EXPECT_TRUE(x >= 0.0 && x <= 1.0);
  const std::vector<double> targets = {0.13, 0.5, 1.7, -0.2};
  auto loss = [&] {
    nn::MatrixD lg, unused;
    (*critic)->Forward(obs, &lg, &cache);
    return (*critic)->CrossEntropyLossAndGrad(lg, targets, &unused);
  };
  nn::MatrixD dlogits;
  (*critic)->Forward(obs, &logits, &cache);
  (*critic)->CrossEntropyLossAndGrad(logits, targets, &dlogits);
  nn::ZeroGrads((*critic)->parameters());
  (*critic)->Backward(cache, dlogits);
  for (nn::Parameter<double>* p : (*critic)->parameters()) {
    const nn::MatrixD analytic = p->grad;
    EXPECT_LT(nn::MaxGradientError(&p->value, analytic, loss), 1e-6) << p->name;
  }
}

// The ablation's plain critic: one output read as V, 0.5 (V - t)^2 whose
// gradient checks against finite differences, and LossAndGrad dispatching.
TEST(DistributionalCriticTest, MseCriticIsOneOutputWithASquaredLoss) {
  v1::CriticConfig cfg;
  cfg.add_hidden_dims(6);
  cfg.set_loss(v1::CriticConfig::MSE);
  auto critic = DistributionalCritic<double>::Create(3, cfg);
  ASSERT_TRUE(critic.ok()) << critic.status();
  EXPECT_TRUE((*critic)->mse());
  Rng rng(4);
  (*critic)->Initialize(&rng);
  const nn::MatrixD obs = nn::RandomMatrix(4, 3, &rng);
  nn::MatrixD logits;
  nn::Mlp<double>::Cache cache;
  (*critic)->Forward(obs, &logits, &cache);
  ASSERT_EQ(logits.cols(), 1);
  const std::vector<double> v = (*critic)->Values(logits);
  for (int r = 0; r < 4; ++r) EXPECT_EQ(v[r], logits(r, 0));
  const std::vector<double> targets = {0.13, 0.5, 1.7, -0.2};
  nn::MatrixD dlogits;
  double want = 0;
  for (int r = 0; r < 4; ++r) want += 0.5 * (v[r] - targets[r]) * (v[r] - targets[r]) / 4;
  EXPECT_NEAR((*critic)->LossAndGrad(logits, targets, &dlogits), want, 1e-12);
  auto loss = [&] {
    nn::MatrixD lg, unused;
    (*critic)->Forward(obs, &lg, &cache);
    return (*critic)->LossAndGrad(lg, targets, &unused);
  };
  (*critic)->Forward(obs, &logits, &cache);
  (*critic)->LossAndGrad(logits, targets, &dlogits);
  nn::ZeroGrads((*critic)->parameters());
  (*critic)->Backward(cache, dlogits);
  for (nn::Parameter<double>* p : (*critic)->parameters()) {
    const nn::MatrixD analytic = p->grad;
    EXPECT_LT(nn::MaxGradientError(&p->value, analytic, loss), 1e-6) << p->name;
  }
  // the default critic's LossAndGrad is its cross-entropy
  auto dist = DistributionalCritic<double>::Create(3, {});
  ASSERT_TRUE(dist.ok());
  EXPECT_FALSE((*dist)->mse());
  (*dist)->Initialize(&rng);
  (*dist)->Forward(obs, &logits, nullptr);
  nn::MatrixD d1, d2;
  EXPECT_EQ((*dist)->LossAndGrad(logits, targets, &d1),
            (*dist)->CrossEntropyLossAndGrad(logits, targets, &d2));
  EXPECT_EQ(d1, d2);
  v1::CriticConfig bad;
  bad.set_loss(static_cast<v1::CriticConfig::Loss>(9));
  EXPECT_FALSE(DistributionalCritic<double>::Create(3, bad).ok());
}

TEST(DistributionalCriticTest, DefaultsAreThePapersAndBadSupportIsRejected) {
  auto critic = DistributionalCritic<float>::Create(5, {});
  ASSERT_TRUE(critic.ok());
  EXPECT_EQ((*critic)->support().atoms(), 201);
  EXPECT_DOUBLE_EQ((*critic)->support().v_min(), 0.0);
  EXPECT_DOUBLE_EQ((*critic)->support().v_max(), 1.0);
  v1::CriticConfig bad;
  bad.set_v_min(1.0);
  bad.set_v_max(0.0);
  EXPECT_FALSE(DistributionalCritic<float>::Create(5, bad).ok());
}

}  // namespace
}  // namespace dehp
