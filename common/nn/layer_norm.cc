#include "common/nn/layer_norm.h"

#include <cmath>

namespace dehp::nn {

template <typename T>
LayerNorm<T>::LayerNorm(int n, const std::string& prefix, double eps) : eps_(eps) {
  gain_.name = prefix + "weight";
  gain_.shape = {n};
  gain_.Resize(1, n);
  gain_.value.setOnes();
  shift_.name = prefix + "bias";
  shift_.shape = {n};
  shift_.Resize(1, n);
}

template <typename T>
void LayerNorm<T>::Forward(const Matrix<T>& x, Matrix<T>* y) const {
  const Eigen::Index n = x.cols();
  y->resize(x.rows(), n);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const auto row = x.row(r).array();
    const T mean = row.mean();
    const T var = (row - mean).square().sum() / T(n);
    const T rstd = T(1) / std::sqrt(var + T(eps_));
    y->row(r).array() =
        (row - mean) * rstd * gain_.value.row(0).array() + shift_.value.row(0).array();
  }
}

template <typename T>
void LayerNorm<T>::Backward(const Matrix<T>& x, const Matrix<T>& dy, Matrix<T>* dx) {
  const Eigen::Index n = x.cols();
  dx->resize(x.rows(), n);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const auto row = x.row(r).array();
    const T mean = row.mean();
    const T var = (row - mean).square().sum() / T(n);
    const T rstd = T(1) / std::sqrt(var + T(eps_));
    const Eigen::Array<T, 1, Eigen::Dynamic> xhat = (row - mean) * rstd;
    const auto g = dy.row(r).array();
    gain_.grad.row(0).array() += g * xhat;
    shift_.grad.row(0).array() += g;
    const Eigen::Array<T, 1, Eigen::Dynamic> dxhat = g * gain_.value.row(0).array();
    dx->row(r).array() = rstd * (dxhat - dxhat.mean() - xhat * (dxhat * xhat).mean());
  }
}

template class LayerNorm<float>;
template class LayerNorm<double>;

}  // namespace dehp::nn
