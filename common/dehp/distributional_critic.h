// The state-value critic V_phi(s) as a categorical distribution over B atoms
// evenly spaced on [v_min, v_max] (paper: 201 atoms on [0, 1]):
// V = sum_b p_b v_b. Trained by cross-entropy against the two-hot
// projection of the return target V_old(s_k) + A_k.
// CriticConfig.loss MSE makes it the ablation's plain critic (issue 14,
// item 3): one linear output read as V(s), trained by 0.5 (V - target)^2.
#ifndef DEHP_COMMON_DEHP_DISTRIBUTIONAL_CRITIC_H_
#define DEHP_COMMON_DEHP_DISTRIBUTIONAL_CRITIC_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "common/nn/mlp.h"
#include "common/rng.h"
#include "dehp/v1/dehp.pb.h"

namespace dehp {

// Evenly spaced atoms and the two-hot projection onto them.
class ValueSupport {
 public:
  ValueSupport(double v_min, double v_max, int atoms);

  int atoms() const { return static_cast<int>(values_.size()); }
  const std::vector<double>& values() const { return values_; }
  double v_min() const { return values_.front(); }
  double v_max() const { return values_.back(); }

  // probs (atoms) gets the target clamped to [v_min, v_max], split linearly
  // between its two neighbouring atoms (one-hot when it lies on an atom).
  void TwoHot(double target, double* probs) const;

 private:
  std::vector<double> values_;
  double spacing_;
};

template <typename T>
class DistributionalCritic {
 public:
  static absl::StatusOr<std::unique_ptr<DistributionalCritic>> Create(
      int obs_dim, const v1::CriticConfig& config);

  const ValueSupport& support() const { return support_; }
  bool mse() const { return mse_; }

  // logits (B, atoms) from normalised observations (B, obs_dim).
  void Forward(const nn::Matrix<T>& obs, nn::Matrix<T>* logits,
               typename nn::Mlp<T>::Cache* cache) const;
  void Backward(const typename nn::Mlp<T>::Cache& cache, const nn::Matrix<T>& dlogits);

  // V(s) per row: the expectation of softmax(logits) over the atoms (MSE:
  // the one output).
  std::vector<double> Values(const nn::Matrix<T>& logits) const;
  // The training loss for this critic's kind: CrossEntropyLossAndGrad, or
  // for MSE the mean over rows of 0.5 (V - target)^2 with dlogits
  // (V - target) / B.
  double LossAndGrad(const nn::Matrix<T>& logits, const std::vector<double>& targets,
                     nn::Matrix<T>* dlogits) const;

  // Mean over rows of -sum_b two_hot(target)_b log softmax(logits)_b; writes
  // its gradient dlogits = (softmax - two_hot) / B.
  double CrossEntropyLossAndGrad(const nn::Matrix<T>& logits, const std::vector<double>& targets,
                                 nn::Matrix<T>* dlogits) const;

  void Initialize(Rng* rng);
  const nn::ParameterList<T>& parameters() const { return params_; }

  // A copy of the same shape and weights, with its own gradients (a
  // data-parallel replica of the learner).
  std::unique_ptr<DistributionalCritic> Clone() const;

 private:
  DistributionalCritic(const std::vector<int>& dims, const ValueSupport& support, bool mse);

  ValueSupport support_;
  bool mse_;
  nn::Mlp<T> mlp_;
  nn::ParameterList<T> params_;
};

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_DISTRIBUTIONAL_CRITIC_H_
