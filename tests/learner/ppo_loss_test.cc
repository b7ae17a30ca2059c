// The PPO surrogate's gradient against finite differences, and clipping that
// switches the gradient off exactly where the clipped objective is flat.
#include "learner/ppo_loss.h"

#include <cmath>

#include "common/dehp/categorical.h"
#include "common/dehp/execution_horizon_head.h"
#include "gtest/gtest.h"
#include "tests/common/nn/gradient_check.h"

namespace dehp {
namespace {

TEST(PpoLossTest, GradientMatchesFiniteDifferencesWithEntropyBonus) {
  Rng rng(1);
  const int b = 6, h = 5;
  nn::MatrixD logits = nn::RandomMatrix(b, h, &rng);
  std::vector<int> hs;
  std::vector<double> lp_old, adv;
  nn::MatrixD logp;
  LogSoftmax(logits, &logp);
  for (int r = 0; r < b; ++r) {
    hs.push_back(1 + static_cast<int>(rng.UniformInt(h)));
    // old log-probs near the current ones so that some ratios are inside the clip range
    lp_old.push_back(logp(r, hs.back() - 1) + 0.3 * rng.Normal());
    adv.push_back(rng.Normal());
  }
  nn::MatrixD grad;
  PpoLossAndGrad(logits, hs, lp_old, adv, 0.2, 0.01, &grad);
  auto loss = [&] {
    nn::MatrixD unused;
    return PpoLossAndGrad(logits, hs, lp_old, adv, 0.2, 0.01, &unused).loss;
  };
  EXPECT_LT(nn::MaxGradientError(&logits, grad, loss), 1e-7);
}

TEST(PpoLossTest, ClippingSwitchesGradientOffWhereObjectiveIsFlat) {
  // One sample per case: ratio rho = exp(lp - lp_old) set via lp_old.
  nn::MatrixD logits = nn::MatrixD::Zero(1, 4);  // uniform: lp = log(1/4)
  const double lp = std::log(0.25);
  const double eps = 0.05;
  struct Case {
    double rho, adv;
    bool gradient;
  };
  const Case cases[] = {
      {1.2, +1.0, false},  // above 1 + eps with A > 0: clipped, flat
      {0.8, -1.0, false},  // below 1 - eps with A < 0: clipped, flat
      {1.2, -1.0, true},   // above with A < 0: unclipped term is the min
      {0.8, +1.0, true},   // below with A > 0: unclipped term is the min
      {1.02, +1.0, true},  // inside the range
  };
  for (const Case& c : cases) {
    nn::MatrixD grad;
    const PpoLossStats st =
        PpoLossAndGrad(logits, {2}, {lp - std::log(c.rho)}, {c.adv}, eps, 0.0, &grad);
    EXPECT_EQ(grad.cwiseAbs().maxCoeff() > 0, c.gradient) << "rho " << c.rho << " A " << c.adv;
    EXPECT_NEAR(st.clip_fraction, std::abs(c.rho - 1) > eps ? 1.0 : 0.0, 1e-12);
    const double clipped = std::clamp(c.rho, 1 - eps, 1 + eps);
    EXPECT_NEAR(st.policy_loss, -std::min(c.rho * c.adv, clipped * c.adv), 1e-12);
  }
}

TEST(PpoLossTest, GradientFlowsThroughHeadParameters) {
  Rng rng(2);
  v1::HeadConfig cfg;
  cfg.add_hidden_dims(8);
  auto head = ExecutionHorizonHead<double>::Create(3, 4, 4, cfg);
  ASSERT_TRUE(head.ok());
  (*head)->Initialize(&rng);
  // move the zero-initialised last layer so that every path is exercised
  for (nn::Parameter<double>* p : (*head)->parameters())
    p->value += nn::RandomMatrix(p->value.rows(), p->value.cols(), &rng, 0.3);
  const nn::MatrixD input = nn::RandomMatrix(5, 7, &rng);
  const std::vector<int> hs = {1, 2, 3, 4, 2};
  const std::vector<double> lp_old = {-1.2, -1.5, -1.3, -1.4, -1.0};
  const std::vector<double> adv = {0.5, -1.0, 2.0, -0.3, 1.1};
  nn::Mlp<double>::Cache cache;
  auto loss = [&] {
    nn::MatrixD logits, unused;
    (*head)->Forward(input, &logits, &cache);
    return PpoLossAndGrad(logits, hs, lp_old, adv, 0.3, 0.02, &unused).loss;
  };
  nn::MatrixD logits, dlogits;
  (*head)->Forward(input, &logits, &cache);
  PpoLossAndGrad(logits, hs, lp_old, adv, 0.3, 0.02, &dlogits);
  nn::ZeroGrads((*head)->parameters());
  (*head)->Backward(cache, dlogits);
  for (nn::Parameter<double>* p : (*head)->parameters()) {
    const nn::MatrixD analytic = p->grad;
    EXPECT_LT(nn::MaxGradientError(&p->value, analytic, loss), 1e-6) << p->name;
  }
}

}  // namespace
}  // namespace dehp
