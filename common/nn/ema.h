// Exponential moving average of parameters: shadow <- d shadow + (1 - d) p.
#ifndef DEHP_COMMON_NN_EMA_H_
#define DEHP_COMMON_NN_EMA_H_

#include <vector>

#include "common/nn/tensor.h"

namespace dehp::nn {

template <typename T>
class Ema {
 public:
  // The shadow starts as a copy of params.
  Ema(const ParameterList<T>& params, double decay);

  void Update(const ParameterList<T>& params);
  // Writes the shadow values into dst (same order and shapes as the source).
  void CopyTo(const ParameterList<T>& dst) const;
  std::vector<Matrix<T>>& shadow() { return shadow_; }
  double decay() const { return decay_; }

 private:
  double decay_;
  std::vector<Matrix<T>> shadow_;
};

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_EMA_H_
