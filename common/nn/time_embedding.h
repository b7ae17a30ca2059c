// Diffusion-time embedding: sinusoid(d) -> Linear(d, 2d) -> Mish ->
// Linear(2d, d), the DPPO "time_embedding" Sequential (indices 1 and 3).
#ifndef DEHP_COMMON_NN_TIME_EMBEDDING_H_
#define DEHP_COMMON_NN_TIME_EMBEDDING_H_

#include <string>
#include <vector>

#include "common/nn/linear.h"
#include "common/nn/tensor.h"

namespace dehp::nn {

// out (B, d) = [sin(t f_0..f_{h-1}), cos(t f_0..f_{h-1})], h = d / 2,
// f_j = exp(-j ln(10000) / (h - 1)). Computed in double, stored as T.
template <typename T>
void SinusoidalEmbedding(const std::vector<double>& t, int dim, Matrix<T>* out);

template <typename T>
class TimeEmbedding {
 public:
  struct Cache {
    Matrix<T> sinusoid;  // (B, d)
    Matrix<T> hidden;    // (B, 2d) before Mish
    Matrix<T> act;       // (B, 2d) after Mish
  };

  // Parameters "<prefix>1.weight" ... "<prefix>3.bias".
  TimeEmbedding(int dim, const std::string& prefix);

  int dim() const { return dim_; }
  // t holds B diffusion steps; out is (B, d).
  void Forward(const std::vector<double>& t, Matrix<T>* out, Cache* cache) const;
  // dout is (B, d); accumulates parameter gradients (t is not differentiable).
  void Backward(const Cache& cache, const Matrix<T>& dout);

  void AppendParameters(ParameterList<T>* out) {
    l1_.AppendParameters(out);
    l2_.AppendParameters(out);
  }

 private:
  int dim_;
  Linear<T> l1_;
  Linear<T> l2_;
};

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_TIME_EMBEDDING_H_
