// Layer normalisation over the feature axis with affine gain and shift
// (PyTorch nn.LayerNorm, biased variance).
#ifndef DEHP_COMMON_NN_LAYER_NORM_H_
#define DEHP_COMMON_NN_LAYER_NORM_H_

#include <string>

#include "common/nn/tensor.h"

namespace dehp::nn {

template <typename T>
class LayerNorm {
 public:
  // Gain starts at 1, shift at 0; named "<prefix>weight" / "<prefix>bias".
  LayerNorm(int n, const std::string& prefix, double eps = 1e-6);

  // x and y are (B, n).
  void Forward(const Matrix<T>& x, Matrix<T>* y) const;
  // Accumulates parameter gradients; writes dx (B, n). Recomputes the row
  // statistics from x instead of caching them.
  void Backward(const Matrix<T>& x, const Matrix<T>& dy, Matrix<T>* dx);

  void AppendParameters(ParameterList<T>* out) {
    out->push_back(&gain_);
    out->push_back(&shift_);
  }

 private:
  double eps_;
  Parameter<T> gain_;
  Parameter<T> shift_;
};

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_LAYER_NORM_H_
