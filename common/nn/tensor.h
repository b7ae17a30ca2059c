// Dense row-major matrices and trainable parameters shared by every layer.
#ifndef DEHP_COMMON_NN_TENSOR_H_
#define DEHP_COMMON_NN_TENSOR_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace dehp::nn {

// Activations are (batch, features), one sample per row, so a row is
// contiguous. Weights are (out, in), the PyTorch layout.
template <typename T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

using MatrixF = Matrix<float>;
using MatrixD = Matrix<double>;

// A trainable tensor with its gradient. `shape` is the exported shape
// (biases are 1-D), `value` stores it as a matrix (biases are (1, n)).
template <typename T>
struct Parameter {
  std::string name;
  std::vector<int64_t> shape;
  Matrix<T> value;
  Matrix<T> grad;

  void Resize(int64_t rows, int64_t cols) {
    value.setZero(rows, cols);
    grad.setZero(rows, cols);
  }
  int64_t size() const { return value.size(); }
};

// Non-owning list of a model's parameters in a fixed order; the order is
// what optimisers, EMA and checkpoints rely on.
template <typename T>
using ParameterList = std::vector<Parameter<T>*>;

template <typename T>
void ZeroGrads(const ParameterList<T>& params) {
  for (Parameter<T>* p : params) p->grad.setZero();
}

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_TENSOR_H_
