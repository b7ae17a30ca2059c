#include "common/dehp/distributional_critic.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/dehp/categorical.h"
#include "common/dehp/execution_horizon_head.h"

namespace dehp {

ValueSupport::ValueSupport(double v_min, double v_max, int atoms) {
  spacing_ = (v_max - v_min) / (atoms - 1);
  for (int b = 0; b < atoms; ++b) values_.push_back(v_min + spacing_ * b);
  values_.back() = v_max;  // exact end point despite rounding
}

void ValueSupport::TwoHot(double target, double* probs) const {
  const int n = atoms();
  std::fill(probs, probs + n, 0.0);
  const double y = std::clamp(target, v_min(), v_max());
  const double pos = (y - v_min()) / spacing_;
  int lo = static_cast<int>(std::floor(pos));
  lo = std::clamp(lo, 0, n - 1);
  const double frac = pos - lo;
  if (lo == n - 1 || frac <= 0.0) {
    probs[lo] = 1.0;
    return;
  }
  probs[lo] = 1.0 - frac;
  probs[lo + 1] = frac;
}

template <typename T>
absl::StatusOr<std::unique_ptr<DistributionalCritic<T>>> DistributionalCritic<T>::Create(
    int obs_dim, const v1::CriticConfig& config) {
  const int atoms = config.atoms() == 0 ? 201 : config.atoms();
  const double v_min = config.has_v_min() ? config.v_min() : 0.0;
  const double v_max = config.has_v_max() ? config.v_max() : 1.0;
  if (obs_dim <= 0) return absl::InvalidArgumentError("critic: obs_dim must be positive");
  if (atoms < 2)
    return absl::InvalidArgumentError(absl::StrCat("critic: atoms must be >= 2, got ", atoms));
  if (!(v_max > v_min) || !std::isfinite(v_min) || !std::isfinite(v_max)) {
    return absl::InvalidArgumentError(
        absl::StrCat("critic: need finite v_min < v_max, got [", v_min, ", ", v_max, "]"));
  }
  std::vector<int> dims = {obs_dim};
  if (config.hidden_dims_size() == 0) {
    dims.insert(dims.end(), {256, 256});
  } else {
    for (int w : config.hidden_dims()) {
      if (w <= 0) return absl::InvalidArgumentError("critic: hidden_dims must be positive");
      dims.push_back(w);
    }
  }
  if (!v1::CriticConfig::Loss_IsValid(config.loss())) {
    return absl::InvalidArgumentError(absl::StrCat("critic: unknown loss value ", config.loss()));
  }
  const bool mse = config.loss() == v1::CriticConfig::MSE;
  dims.push_back(mse ? 1 : atoms);
  return std::unique_ptr<DistributionalCritic<T>>(
      new DistributionalCritic<T>(dims, ValueSupport(v_min, v_max, atoms), mse));
}

template <typename T>
DistributionalCritic<T>::DistributionalCritic(const std::vector<int>& dims,
                                              const ValueSupport& support, bool mse)
    : support_(support),
      mse_(mse),
      mlp_(dims, [](int i) { return absl::StrCat("critic.layers.", i, "."); }) {
  mlp_.AppendParameters(&params_);
}

template <typename T>
void DistributionalCritic<T>::Forward(const nn::Matrix<T>& obs, nn::Matrix<T>* logits,
                                      typename nn::Mlp<T>::Cache* cache) const {
  mlp_.Forward(obs, logits, cache);
}

template <typename T>
void DistributionalCritic<T>::Backward(const typename nn::Mlp<T>::Cache& cache,
                                       const nn::Matrix<T>& dlogits) {
  mlp_.Backward(cache, dlogits, nullptr);
}

template <typename T>
std::vector<double> DistributionalCritic<T>::Values(const nn::Matrix<T>& logits) const {
  if (mse_) {
    std::vector<double> v(logits.rows());
    for (Eigen::Index r = 0; r < logits.rows(); ++r) v[r] = static_cast<double>(logits(r, 0));
    return v;
  }
  nn::Matrix<T> logp;
  LogSoftmax(logits, &logp);
  std::vector<double> v(logits.rows(), 0.0);
  for (Eigen::Index r = 0; r < logits.rows(); ++r) {
    for (int b = 0; b < support_.atoms(); ++b) {
      v[r] += std::exp(static_cast<double>(logp(r, b))) * support_.values()[b];
    }
  }
  return v;
}

template <typename T>
double DistributionalCritic<T>::CrossEntropyLossAndGrad(const nn::Matrix<T>& logits,
                                                        const std::vector<double>& targets,
                                                        nn::Matrix<T>* dlogits) const {
  nn::Matrix<T> logp;
  LogSoftmax(logits, &logp);
  const Eigen::Index batch = logits.rows();
  const int n = support_.atoms();
  dlogits->resize(batch, n);
  std::vector<double> target(n);
  double loss = 0.0;
  for (Eigen::Index r = 0; r < batch; ++r) {
    support_.TwoHot(targets[r], target.data());
    for (int b = 0; b < n; ++b) {
      loss -= target[b] * static_cast<double>(logp(r, b));
      (*dlogits)(r, b) = static_cast<T>((std::exp(static_cast<double>(logp(r, b))) - target[b]) /
                                        static_cast<double>(batch));
    }
  }
  return loss / static_cast<double>(batch);
}

template <typename T>
double DistributionalCritic<T>::LossAndGrad(const nn::Matrix<T>& logits,
                                            const std::vector<double>& targets,
                                            nn::Matrix<T>* dlogits) const {
  if (!mse_) return CrossEntropyLossAndGrad(logits, targets, dlogits);
  const Eigen::Index batch = logits.rows();
  dlogits->resize(batch, 1);
  double loss = 0.0;
  for (Eigen::Index r = 0; r < batch; ++r) {
    const double e = static_cast<double>(logits(r, 0)) - targets[r];
    loss += 0.5 * e * e;
    (*dlogits)(r, 0) = static_cast<T>(e / static_cast<double>(batch));
  }
  return loss / static_cast<double>(batch);
}

template <typename T>
void DistributionalCritic<T>::Initialize(Rng* rng) {
  InitializeLinearDefault(params_, rng);
}

template <typename T>
std::unique_ptr<DistributionalCritic<T>> DistributionalCritic<T>::Clone() const {
  std::vector<int> dims = {mlp_.in()};
  for (int i = 0; i < mlp_.num_layers(); ++i) dims.push_back(mlp_.layer(i).out());
  std::unique_ptr<DistributionalCritic<T>> copy(new DistributionalCritic<T>(dims, support_, mse_));
  for (size_t i = 0; i < params_.size(); ++i) copy->params_[i]->value = params_[i]->value;
  return copy;
}

template class DistributionalCritic<float>;
template class DistributionalCritic<double>;

}  // namespace dehp
