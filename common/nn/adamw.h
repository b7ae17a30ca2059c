// AdamW with decoupled weight decay (PyTorch torch.optim.AdamW semantics):
//   p <- p (1 - lr wd);  m <- b1 m + (1 - b1) g;  v <- b2 v + (1 - b2) g^2
//   p <- p - lr (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)
#ifndef DEHP_COMMON_NN_ADAMW_H_
#define DEHP_COMMON_NN_ADAMW_H_

#include <cstdint>
#include <vector>

#include "common/nn/tensor.h"

namespace dehp::nn {

struct AdamWOptions {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 1e-6;
};

template <typename T>
class AdamW {
 public:
  // Keeps pointers to params; they must outlive the optimiser.
  AdamW(ParameterList<T> params, const AdamWOptions& options);

  // One update with learning rate lr from the accumulated gradients.
  void Step(double lr);

  int64_t step_count() const { return step_; }
  void set_step_count(int64_t step) { step_ = step; }
  // First and second moments, one per parameter, same shapes.
  std::vector<Matrix<T>>& first_moments() { return m_; }
  std::vector<Matrix<T>>& second_moments() { return v_; }
  const ParameterList<T>& params() const { return params_; }

 private:
  ParameterList<T> params_;
  AdamWOptions options_;
  std::vector<Matrix<T>> m_;
  std::vector<Matrix<T>> v_;
  int64_t step_ = 0;
};

// Scales all gradients so their global L2 norm is at most max_norm; returns
// the norm before clipping.
template <typename T>
double ClipGradNorm(const ParameterList<T>& params, double max_norm);

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_ADAMW_H_
