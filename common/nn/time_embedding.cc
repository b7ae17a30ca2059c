#include "common/nn/time_embedding.h"

#include <cmath>

#include "common/nn/mish.h"

namespace dehp::nn {

template <typename T>
void SinusoidalEmbedding(const std::vector<double>& t, int dim, Matrix<T>* out) {
  const int half = dim / 2;
  out->resize(static_cast<Eigen::Index>(t.size()), dim);
  const double scale = std::log(10000.0) / (half - 1);
  for (size_t b = 0; b < t.size(); ++b) {
    for (int j = 0; j < half; ++j) {
      const double arg = t[b] * std::exp(-scale * j);
      (*out)(b, j) = static_cast<T>(std::sin(arg));
      (*out)(b, half + j) = static_cast<T>(std::cos(arg));
    }
  }
}

template <typename T>
TimeEmbedding<T>::TimeEmbedding(int dim, const std::string& prefix)
    : dim_(dim), l1_(dim, 2 * dim, prefix + "1."), l2_(2 * dim, dim, prefix + "3.") {}

template <typename T>
void TimeEmbedding<T>::Forward(const std::vector<double>& t, Matrix<T>* out, Cache* cache) const {
  SinusoidalEmbedding(t, dim_, &cache->sinusoid);
  l1_.Forward(cache->sinusoid, &cache->hidden);
  MishForward(cache->hidden, &cache->act);
  l2_.Forward(cache->act, out);
}

template <typename T>
void TimeEmbedding<T>::Backward(const Cache& cache, const Matrix<T>& dout) {
  Matrix<T> dact;
  l2_.Backward(cache.act, dout, &dact);
  MishBackward(cache.hidden, dact, &dact);
  l1_.Backward(cache.sinusoid, dact, nullptr);
}

template void SinusoidalEmbedding<float>(const std::vector<double>&, int, MatrixF*);
template void SinusoidalEmbedding<double>(const std::vector<double>&, int, MatrixD*);
template class TimeEmbedding<float>;
template class TimeEmbedding<double>;

}  // namespace dehp::nn
