// A frozen weight matrix repacked for fast small-batch products y = x W^T.
//
// W (N, K) is stored as ceil(N / 32) panels, each K rows of 32 consecutive
// output columns (zero-padded), so one AVX-512 micro-kernel streams a panel
// while keeping up to 8 batch rows x 32 outputs in registers. The kernel is
// selected at run time (the binary itself targets x86-64-v3); without
// AVX-512 products go to Gemm().
//
// Packing happens once, when the weights are frozen (ChunkSampler). The
// packed copy does not follow later changes to the source matrix.
#ifndef DEHP_COMMON_NN_PACKED_MATRIX_H_
#define DEHP_COMMON_NN_PACKED_MATRIX_H_

#include <vector>

#include "common/nn/gemm.h"
#include "common/nn/tensor.h"

namespace dehp::nn {

class PackedMatrix {
 public:
  // True when the CPU runs the AVX-512 kernel.
  static bool KernelAvailable();

  PackedMatrix() = default;
  // w is (N, K); a strided view (a column block) is fine.
  explicit PackedMatrix(ConstView<float> w);

  int rows() const { return n_; }  // N, outputs
  int cols() const { return k_; }  // K, inputs

  // y (B, N) = x (B, K) W^T, or y += x W^T when accumulate (y must then be
  // (B, N) already).
  void MultiplyTransposed(ConstView<float> x, bool accumulate, MatrixF* y) const;

 private:
  int n_ = 0;
  int k_ = 0;
  std::vector<float> panels_;  // (ceil(N/32), K, 32), 64-byte aligned rows
  MatrixF plain_;              // the unpacked copy, for the fallback path
};

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_PACKED_MATRIX_H_
