// A frozen weight matrix repacked for fast small-batch products y = x W^T.
//
// W (N, K) is stored as ceil(N / 32) panels of 32 consecutive output columns
// (zero-padded), each as two halves one after the other: K rows of columns
// 0-15, then K rows of columns 16-31. The AVX-512 micro-kernel streams both
// halves of a panel while keeping up to 8 batch rows x 32 outputs in
// registers; its AVX2 + FMA sibling streams one half, as one sequential
// stream, with up to 6 rows x 16 outputs. Both compute
// every output as the same chain of FMAs, so their results are bit-identical.
// The kernel is selected at run time; without AVX2 (or with a forced GEMM
// backend) products go to Gemm().
//
// Packing happens once, when the weights are frozen (ChunkSampler). The
// packed copy does not follow later changes to the source matrix.
#ifndef DEHP_COMMON_NN_PACKED_MATRIX_H_
#define DEHP_COMMON_NN_PACKED_MATRIX_H_

#include <vector>

#include "common/nn/gemm.h"
#include "common/nn/tensor.h"

namespace dehp::nn {

enum class PackedKernel { kAuto, kAvx512, kAvx2, kPlain };
const char* PackedKernelName(PackedKernel kernel);

class PackedMatrix {
 public:
  // True when the CPU runs a packed kernel (AVX-512, or AVX2 + FMA).
  static bool KernelAvailable();
  // The fastest kernel this CPU runs, and whether it runs `kernel`.
  static PackedKernel BestKernel();
  static bool Supports(PackedKernel kernel);
  // Forces a kernel for every PackedMatrix (tests, benchmarks; kAuto: the
  // best). False, and nothing changes, if the CPU cannot run it. Not
  // thread-safe: set it before products run.
  static bool SetKernel(PackedKernel kernel);
  // What products use now (kPlain also when a GEMM backend is forced).
  static PackedKernel ActiveKernel();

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
