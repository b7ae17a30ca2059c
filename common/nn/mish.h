// Mish(x) = x * tanh(softplus(x)), elementwise.
//
// Computed as x * n / (n + 2) with n = e^x (e^x + 2), which equals
// tanh(log(1 + e^x)) exactly and needs one exp per element. For x > 20 the
// ratio is 1 to float precision, so the exponent is clamped there.
#ifndef DEHP_COMMON_NN_MISH_H_
#define DEHP_COMMON_NN_MISH_H_

#include "common/nn/tensor.h"

namespace dehp::nn {

// x and y are (B, n); y may alias x.
template <typename T>
void MishForward(const Matrix<T>& x, Matrix<T>* y);

// dx = dy * Mish'(x); x, dy, dx are (B, n); dx may alias dy.
template <typename T>
void MishBackward(const Matrix<T>& x, const Matrix<T>& dy, Matrix<T>* dx);

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_MISH_H_
