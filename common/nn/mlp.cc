#include "common/nn/mlp.h"

#include "common/nn/mish.h"

namespace dehp::nn {

template <typename T>
Mlp<T>::Mlp(const std::vector<int>& dims, const std::function<std::string(int)>& layer_prefix) {
  for (size_t i = 0; i + 1 < dims.size(); ++i) {
    layers_.emplace_back(dims[i], dims[i + 1], layer_prefix(static_cast<int>(i)));
  }
}

template <typename T>
void Mlp<T>::Forward(const Matrix<T>& x, Matrix<T>* y, Cache* cache) const {
  const int n = num_layers();
  if (cache != nullptr) {
    cache->inputs.resize(n);
    cache->pre.resize(n);
    cache->inputs[0] = x;
  }
  Matrix<T> cur = x;
  Matrix<T> next;
  for (int i = 0; i < n; ++i) {
    layers_[i].Forward(cur, &next);
    if (i + 1 == n) break;
    if (cache != nullptr) cache->pre[i] = next;
    MishForward(next, &cur);
    if (cache != nullptr) cache->inputs[i + 1] = cur;
  }
  *y = std::move(next);
}

template <typename T>
void Mlp<T>::Backward(const Cache& cache, const Matrix<T>& dy, Matrix<T>* dx) {
  Matrix<T> grad = dy;
  Matrix<T> below;
  for (int i = num_layers() - 1; i >= 0; --i) {
    const bool need_dx = i > 0 || dx != nullptr;
    layers_[i].Backward(cache.inputs[i], grad, need_dx ? &below : nullptr);
    if (i == 0) break;
    MishBackward(cache.pre[i - 1], below, &grad);
  }
  if (dx != nullptr) *dx = std::move(below);
}

template class Mlp<float>;
template class Mlp<double>;

}  // namespace dehp::nn
