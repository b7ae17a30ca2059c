#include "common/nn/mish.h"

namespace dehp::nn {

template <typename T>
void MishForward(const Matrix<T>& x, Matrix<T>* y) {
  y->resize(x.rows(), x.cols());
  const auto xa = x.array();
  const auto e = xa.min(T(20)).exp();
  const auto n = e * (e + T(2));
  y->array() = xa * n / (n + T(2));
}

template <typename T>
void MishBackward(const Matrix<T>& x, const Matrix<T>& dy, Matrix<T>* dx) {
  dx->resize(x.rows(), x.cols());
  const auto xa = x.array();
  const auto e = xa.min(T(20)).exp();
  const auto n = e * (e + T(2));
  const auto d = n + T(2);
  // Mish'(x) = w + x dw/dx with w = n / (n + 2), dw/dx = 4 e (e + 1) / (n + 2)^2.
  dx->array() = dy.array() * (n / d + xa * T(4) * e * (e + T(1)) / (d * d));
}

template void MishForward<float>(const MatrixF&, MatrixF*);
template void MishForward<double>(const MatrixD&, MatrixD*);
template void MishBackward<float>(const MatrixF&, const MatrixF&, MatrixF*);
template void MishBackward<double>(const MatrixD&, const MatrixD&, MatrixD*);

}  // namespace dehp::nn
