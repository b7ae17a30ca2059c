#include "common/nn/adamw.h"

#include <cmath>

namespace dehp::nn {

template <typename T>
AdamW<T>::AdamW(ParameterList<T> params, const AdamWOptions& options)
    : params_(std::move(params)), options_(options) {
  for (const Parameter<T>* p : params_) {
    m_.push_back(Matrix<T>::Zero(p->value.rows(), p->value.cols()));
    v_.push_back(Matrix<T>::Zero(p->value.rows(), p->value.cols()));
  }
}

template <typename T>
void AdamW<T>::Step(double lr) {
  ++step_;
  const double bc1 = 1.0 - std::pow(options_.beta1, static_cast<double>(step_));
  const double bc2 = 1.0 - std::pow(options_.beta2, static_cast<double>(step_));
  const T b1 = T(options_.beta1);
  const T b2 = T(options_.beta2);
  const T decay = T(1.0 - lr * options_.weight_decay);
  const T step_size = T(lr / bc1);
  const T sqrt_bc2 = T(std::sqrt(bc2));
  const T eps = T(options_.eps);
  for (size_t i = 0; i < params_.size(); ++i) {
    auto p = params_[i]->value.array();
    const auto g = params_[i]->grad.array();
    auto m = m_[i].array();
    auto v = v_[i].array();
    p *= decay;
    m = b1 * m + (T(1) - b1) * g;
    v = b2 * v + (T(1) - b2) * g.square();
    p -= step_size * m / (v.sqrt() / sqrt_bc2 + eps);
  }
}

template <typename T>
double ClipGradNorm(const ParameterList<T>& params, double max_norm) {
  double sq = 0.0;
  for (const Parameter<T>* p : params) sq += p->grad.template cast<double>().squaredNorm();
  const double norm = std::sqrt(sq);
  if (norm > max_norm && norm > 0.0) {
    const T scale = T(max_norm / (norm + 1e-6));
    for (Parameter<T>* p : params) p->grad *= scale;
  }
  return norm;
}

template class AdamW<float>;
template class AdamW<double>;
template double ClipGradNorm<float>(const ParameterList<float>&, double);
template double ClipGradNorm<double>(const ParameterList<double>&, double);

}  // namespace dehp::nn
