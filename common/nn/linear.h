// Fully connected layer y = x W^T + b (PyTorch nn.Linear semantics).
#ifndef DEHP_COMMON_NN_LINEAR_H_
#define DEHP_COMMON_NN_LINEAR_H_

#include <string>

#include "common/nn/gemm.h"
#include "common/nn/tensor.h"

namespace dehp::nn {

template <typename T>
class Linear {
 public:
  // Weight (out, in) and bias (out) named "<prefix>weight" / "<prefix>bias".
  Linear(int in, int out, const std::string& prefix);

  int in() const { return static_cast<int>(weight_.value.cols()); }
  int out() const { return static_cast<int>(weight_.value.rows()); }

  // x is (B, in), y is (B, out).
  void Forward(const Matrix<T>& x, Matrix<T>* y) const;
  // Same, reading x as a strided view (e.g. a column block of a wider matrix).
  void Forward(ConstView<T> x, Matrix<T>* y) const;

  // Accumulates dW += dy^T x and db += colsum(dy); writes dx = dy W when dx
  // is non-null. x is (B, in), dy is (B, out), dx is (B, in).
  void Backward(const Matrix<T>& x, const Matrix<T>& dy, Matrix<T>* dx);

  Parameter<T>& weight() { return weight_; }
  Parameter<T>& bias() { return bias_; }
  const Parameter<T>& weight() const { return weight_; }
  const Parameter<T>& bias() const { return bias_; }
  void AppendParameters(ParameterList<T>* out) {
    out->push_back(&weight_);
    out->push_back(&bias_);
  }

 private:
  Parameter<T> weight_;
  Parameter<T> bias_;
};

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_LINEAR_H_
