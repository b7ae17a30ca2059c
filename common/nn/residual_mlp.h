// DPPO's ResidualMLP: Linear(in, w), then pre-activation residual blocks
// y = x + L2(Mish(LN2(L1(Mish(LN1(x)))))) (LN only when enabled, eps 1e-6),
// then Linear(w, out). Parameter names follow DPPO's state dict:
// "<prefix>layers.0.weight", "<prefix>layers.1.l1.weight",
// "<prefix>layers.1.norm1.weight", ..., "<prefix>layers.<n+1>.bias".
#ifndef DEHP_COMMON_NN_RESIDUAL_MLP_H_
#define DEHP_COMMON_NN_RESIDUAL_MLP_H_

#include <memory>
#include <string>
#include <vector>

#include "common/nn/layer_norm.h"
#include "common/nn/linear.h"
#include "common/nn/packed_matrix.h"
#include "common/nn/tensor.h"

namespace dehp::nn {

template <typename T>
class ResidualBlock {
 public:
  struct Cache {
    Matrix<T> x;   // block input (B, w)
    Matrix<T> a1;  // LN1(x) or x
    Matrix<T> m1;  // Mish(a1)
    Matrix<T> h1;  // L1(m1)
    Matrix<T> a2;  // LN2(h1) or h1
    Matrix<T> m2;  // Mish(a2)
  };

  ResidualBlock(int width, bool use_layernorm, const std::string& prefix);

  // x and y are (B, w) and must not alias; cache may be null for inference.
  void Forward(const Matrix<T>& x, Matrix<T>* y, Cache* cache) const;
  // dy is (B, w); writes dx (B, w).
  void Backward(const Cache& cache, const Matrix<T>& dy, Matrix<T>* dx);

  void AppendParameters(ParameterList<T>* out);

  const Linear<T>& l1() const { return l1_; }
  const Linear<T>& l2() const { return l2_; }
  const LayerNorm<T>* norm1() const { return norm1_.get(); }  // null without LN
  const LayerNorm<T>* norm2() const { return norm2_.get(); }

 private:
  Linear<T> l1_;
  Linear<T> l2_;
  std::unique_ptr<LayerNorm<T>> norm1_;
  std::unique_ptr<LayerNorm<T>> norm2_;
};

template <typename T>
class ResidualMlp {
 public:
  struct Cache {
    Matrix<T> input;  // (B, in)
    std::vector<typename ResidualBlock<T>::Cache> blocks;
    Matrix<T> last_hidden;  // input of the output layer (B, w)
    // Output of the first layer and of every block, recorded only when
    // record_outputs is set (per-layer parity checks).
    bool record_outputs = false;
    std::vector<Matrix<T>> block_outputs;
  };

  // hidden_dims = [w] * n, n odd (n = 1 means no residual block).
  ResidualMlp(int in, const std::vector<int>& hidden_dims, int out, bool use_layernorm,
              const std::string& prefix);

  int num_blocks() const { return static_cast<int>(blocks_.size()); }
  int width() const { return first_.out(); }
  Linear<T>& first() { return first_; }
  const Linear<T>& first() const { return first_; }
  const ResidualBlock<T>& block(int i) const { return *blocks_[i]; }
  const Linear<T>& last() const { return last_; }

  // x is (B, in), y is (B, out).
  void Forward(const Matrix<T>& x, Matrix<T>* y, Cache* cache) const;
  // Runs everything after the first layer: h0 is (B, w) = first(x).
  void ForwardFromHidden(const Matrix<T>& h0, Matrix<T>* y, Cache* cache) const;
  // dy is (B, out); dx (B, in) is written when non-null.
  void Backward(const Cache& cache, const Matrix<T>& dy, Matrix<T>* dx);

  void AppendParameters(ParameterList<T>* out);

 private:
  Linear<T> first_;
  std::vector<std::unique_ptr<ResidualBlock<T>>> blocks_;
  Linear<T> last_;
};

// Inference-only copy of a float ResidualMlp's layers after the first, with
// every weight packed for small-batch products (PackedMatrix). Computes the
// same function as ResidualMlp::ForwardFromHidden; snapshot of the weights at
// construction.
class FrozenResidualMlp {
 public:
  explicit FrozenResidualMlp(const ResidualMlp<float>& mlp);

  // h0 is (B, w) = first(x); y is (B, out). Not thread-safe (scratch).
  void ForwardFromHidden(const MatrixF& h0, MatrixF* y);

 private:
  struct Block {
    PackedMatrix l1, l2;
    Eigen::RowVectorXf b1, b2;
    const LayerNorm<float>* norm1;
    const LayerNorm<float>* norm2;
  };
  // y = x W^T + b with packed W.
  static void Affine(const PackedMatrix& w, const Eigen::RowVectorXf& b, const MatrixF& x,
                     MatrixF* y);

  std::vector<Block> blocks_;
  PackedMatrix last_;
  Eigen::RowVectorXf last_bias_;
  MatrixF cur_, next_, a_, m_, h_;
};

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_RESIDUAL_MLP_H_
