// C = alpha * op(A) * op(B) + beta * C over row-major views.
//
// Float products large enough to profit go to OpenBLAS (when built with
// DEHP_USE_OPENBLAS); small ones and all double products stay in Eigen.
// OpenBLAS is pinned to one thread: parallelism is ours, across envs and
// batch shards, so results never depend on a BLAS thread count.
#ifndef DEHP_COMMON_NN_GEMM_H_
#define DEHP_COMMON_NN_GEMM_H_

#include "common/nn/tensor.h"

namespace dehp::nn {

// Lets OpenBLAS use n threads for the large products of training (pretrain
// only: sampling and the head stay pinned to one). A no-op without OpenBLAS.
void SetBlasThreads(int n);

// A strided row-major view: element (r, c) is data[r * ld + c].
template <typename T>
struct ConstView {
  const T* data;
  int rows;
  int cols;
  int ld;
};

template <typename T>
ConstView<T> View(const Matrix<T>& m) {
  return {m.data(), static_cast<int>(m.rows()), static_cast<int>(m.cols()),
          static_cast<int>(m.cols())};
}

// Columns [c0, c0 + n) of m.
template <typename T>
ConstView<T> ColBlock(const Matrix<T>& m, int c0, int n) {
  return {m.data() + c0, static_cast<int>(m.rows()), n, static_cast<int>(m.cols())};
}

// op(A) is (M, K), op(B) is (K, N), C is (M, N) and must already have that
// shape when beta != 0; when beta == 0 C is resized.
template <typename T>
void Gemm(ConstView<T> a, bool trans_a, ConstView<T> b, bool trans_b, T alpha, T beta,
          Matrix<T>* c);

// Which backend float products use; for benchmarks and tests.
enum class GemmBackend { kAuto, kEigen, kBlas };
void SetGemmBackend(GemmBackend backend);
GemmBackend GetGemmBackend();
// True when this build can hand products to OpenBLAS.
bool HaveBlas();

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_GEMM_H_
