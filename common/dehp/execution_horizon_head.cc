#include "common/dehp/execution_horizon_head.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace dehp {

template <typename T>
void InitializeLinearDefault(const nn::ParameterList<T>& params, Rng* rng) {
  for (size_t i = 0; i + 1 < params.size(); i += 2) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(params[i]->value.cols()));
    for (nn::Parameter<T>* p : {params[i], params[i + 1]}) {
      for (Eigen::Index k = 0; k < p->value.size(); ++k) {
        p->value.data()[k] = static_cast<T>((2.0 * rng->Uniform() - 1.0) * bound);
      }
    }
  }
}

template <typename T>
absl::StatusOr<std::unique_ptr<ExecutionHorizonHead<T>>> ExecutionHorizonHead<T>::Create(
    int obs_dim, int chunk_dim, int horizon, const v1::HeadConfig& config) {
  if (obs_dim <= 0 || chunk_dim <= 0 || horizon <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("horizon head: obs_dim ", obs_dim,
                                                   ", chunk_dim ", chunk_dim, " and horizon ",
                                                   horizon, " must all be positive"));
  }
  const bool sees_chunk = config.inputs() != v1::HeadConfig::OBS_ONLY;
  if (!v1::HeadConfig::Inputs_IsValid(config.inputs())) {
    return absl::InvalidArgumentError(
        absl::StrCat("horizon head: unknown inputs value ", config.inputs()));
  }
  const int warm_h = config.warm_start_h();
  const double warm_prob = config.has_warm_start_prob() ? config.warm_start_prob() : 0.9;
  if (warm_h < 0 || warm_h > horizon) {
    return absl::InvalidArgumentError(absl::StrCat(
        "horizon head: warm_start_h must be 0 (uniform prior) or 1..", horizon, ", got ", warm_h));
  }
  if (warm_h > 0 && !(warm_prob > 1.0 / horizon && warm_prob < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("horizon head: warm_start_prob must be in (1/",
                                                   horizon, ", 1), got ", warm_prob));
  }
  std::vector<int> dims = {sees_chunk ? obs_dim + chunk_dim : obs_dim};
  if (config.hidden_dims_size() == 0) {
    dims.insert(dims.end(), {256, 256});
  } else {
    for (int w : config.hidden_dims()) {
      if (w <= 0) return absl::InvalidArgumentError("horizon head: hidden_dims must be positive");
      dims.push_back(w);
    }
  }
  dims.push_back(horizon);
  return std::unique_ptr<ExecutionHorizonHead<T>>(
      new ExecutionHorizonHead<T>(dims, horizon, sees_chunk, warm_h, warm_prob));
}

template <typename T>
ExecutionHorizonHead<T>::ExecutionHorizonHead(const std::vector<int>& dims, int horizon,
                                              bool sees_chunk, int warm_h, double warm_prob)
    : horizon_(horizon),
      sees_chunk_(sees_chunk),
      warm_h_(warm_h),
      warm_prob_(warm_prob),
      mlp_(dims, [](int i) { return absl::StrCat("head.layers.", i, "."); }) {
  mlp_.AppendParameters(&params_);
}

template <typename T>
void ExecutionHorizonHead<T>::MakeInput(const nn::Matrix<T>& obs, const nn::Matrix<T>& chunk,
                                        nn::Matrix<T>* input) const {
  if (!sees_chunk_) {
    *input = obs;
    return;
  }
  input->resize(obs.rows(), obs.cols() + chunk.cols());
  input->leftCols(obs.cols()) = obs;
  input->rightCols(chunk.cols()) = chunk;
}

template <typename T>
void ExecutionHorizonHead<T>::Forward(const nn::Matrix<T>& input, nn::Matrix<T>* logits,
                                      typename nn::Mlp<T>::Cache* cache) const {
  mlp_.Forward(input, logits, cache);
}

template <typename T>
void ExecutionHorizonHead<T>::Backward(const typename nn::Mlp<T>::Cache& cache,
                                       const nn::Matrix<T>& dlogits) {
  mlp_.Backward(cache, dlogits, nullptr);
}

template <typename T>
void ExecutionHorizonHead<T>::Initialize(Rng* rng) {
  InitializeLinearDefault(params_, rng);
  nn::Linear<T>& last = mlp_.layer(mlp_.num_layers() - 1);
  last.weight().value.setZero();
  last.bias().value.setZero();
  if (warm_h_ > 0) {
    // softmax(b) with b_h = log(p (H - 1) / (1 - p)) and 0 elsewhere gives
    // h the probability p and each other horizon (1 - p) / (H - 1).
    last.bias().value.data()[warm_h_ - 1] =
        static_cast<T>(std::log(warm_prob_ * (horizon_ - 1) / (1.0 - warm_prob_)));
  }
}

template <typename T>
std::unique_ptr<ExecutionHorizonHead<T>> ExecutionHorizonHead<T>::Clone() const {
  std::vector<int> dims = {mlp_.in()};
  for (int i = 0; i < mlp_.num_layers(); ++i) dims.push_back(mlp_.layer(i).out());
  std::unique_ptr<ExecutionHorizonHead<T>> copy(
      new ExecutionHorizonHead<T>(dims, horizon_, sees_chunk_, warm_h_, warm_prob_));
  for (size_t i = 0; i < params_.size(); ++i) copy->params_[i]->value = params_[i]->value;
  return copy;
}

template class ExecutionHorizonHead<float>;
template class ExecutionHorizonHead<double>;
template void InitializeLinearDefault<float>(const nn::ParameterList<float>&, Rng*);
template void InitializeLinearDefault<double>(const nn::ParameterList<double>&, Rng*);

}  // namespace dehp
