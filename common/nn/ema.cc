#include "common/nn/ema.h"

namespace dehp::nn {

template <typename T>
Ema<T>::Ema(const ParameterList<T>& params, double decay) : decay_(decay) {
  for (const Parameter<T>* p : params) shadow_.push_back(p->value);
}

template <typename T>
void Ema<T>::Update(const ParameterList<T>& params) {
  const T d = T(decay_);
  for (size_t i = 0; i < params.size(); ++i) {
    shadow_[i] = d * shadow_[i] + (T(1) - d) * params[i]->value;
  }
}

template <typename T>
void Ema<T>::CopyTo(const ParameterList<T>& dst) const {
  for (size_t i = 0; i < dst.size(); ++i) dst[i]->value = shadow_[i];
}

template class Ema<float>;
template class Ema<double>;

}  // namespace dehp::nn
