// Plain MLP: Linear -> Mish -> ... -> Linear (no activation after the last
// layer). Used for the diffusion cond encoder, the horizon head and critic.
#ifndef DEHP_COMMON_NN_MLP_H_
#define DEHP_COMMON_NN_MLP_H_

#include <functional>
#include <string>
#include <vector>

#include "common/nn/linear.h"
#include "common/nn/tensor.h"

namespace dehp::nn {

template <typename T>
class Mlp {
 public:
  struct Cache {
    std::vector<Matrix<T>> inputs;  // input of layer i, (B, dims[i])
    std::vector<Matrix<T>> pre;     // output of layer i before Mish (hidden layers)
  };

  // dims = [in, h1, ..., out]; layer i's parameters are prefixed by
  // layer_prefix(i), e.g. "network.cond_mlp.moduleList.0.linear_1.".
  Mlp(const std::vector<int>& dims, const std::function<std::string(int)>& layer_prefix);

  int in() const { return layers_.front().in(); }
  int out() const { return layers_.back().out(); }
  int num_layers() const { return static_cast<int>(layers_.size()); }
  Linear<T>& layer(int i) { return layers_[i]; }
  const Linear<T>& layer(int i) const { return layers_[i]; }

  // x is (B, in), y is (B, out). cache may be null for inference.
  void Forward(const Matrix<T>& x, Matrix<T>* y, Cache* cache) const;
  // dy is (B, out); dx (B, in) is written when non-null.
  void Backward(const Cache& cache, const Matrix<T>& dy, Matrix<T>* dx);

  void AppendParameters(ParameterList<T>* out) {
    for (Linear<T>& l : layers_) l.AppendParameters(out);
  }

 private:
  std::vector<Linear<T>> layers_;
};

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_MLP_H_
