#include "common/nn/linear.h"

namespace dehp::nn {

template <typename T>
Linear<T>::Linear(int in, int out, const std::string& prefix) {
  weight_.name = prefix + "weight";
  weight_.shape = {out, in};
  weight_.Resize(out, in);
  bias_.name = prefix + "bias";
  bias_.shape = {out};
  bias_.Resize(1, out);
}

template <typename T>
void Linear<T>::Forward(const Matrix<T>& x, Matrix<T>* y) const {
  Forward(View(x), y);
}

template <typename T>
void Linear<T>::Forward(ConstView<T> x, Matrix<T>* y) const {
  // y starts as the broadcast bias so the product accumulates onto it.
  y->resize(x.rows, out());
  y->rowwise() = bias_.value.row(0);
  Gemm<T>(x, false, View(weight_.value), true, T(1), T(1), y);
}

template <typename T>
void Linear<T>::Backward(const Matrix<T>& x, const Matrix<T>& dy, Matrix<T>* dx) {
  // dW (out, in) += dy^T (out, B) * x (B, in)
  Gemm<T>(View(dy), true, View(x), false, T(1), T(1), &weight_.grad);
  bias_.grad.row(0) += dy.colwise().sum();
  if (dx != nullptr) Gemm<T>(View(dy), false, View(weight_.value), false, T(1), T(0), dx);
}

template class Linear<float>;
template class Linear<double>;

}  // namespace dehp::nn
