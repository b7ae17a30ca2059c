#include "common/nn/gemm.h"

#include <Eigen/Core>
#include <atomic>

#ifdef DEHP_HAVE_OPENBLAS
#include <cblas.h>
#endif

namespace dehp::nn {
namespace {

std::atomic<GemmBackend> g_backend{GemmBackend::kAuto};

template <typename T>
using Map = Eigen::Map<const Matrix<T>, 0, Eigen::OuterStride<>>;

template <typename T>
Map<T> AsEigen(ConstView<T> v) {
  return Map<T>(v.data, v.rows, v.cols, Eigen::OuterStride<>(v.ld));
}

template <typename T>
void EigenGemm(ConstView<T> a, bool ta, ConstView<T> b, bool tb, T alpha, T beta, Matrix<T>* c) {
  const Map<T> ma = AsEigen(a);
  const Map<T> mb = AsEigen(b);
  if (beta == T(0))
    c->setZero();
  else if (beta != T(1))
    *c *= beta;
  if (!ta && !tb)
    c->noalias() += alpha * ma * mb;
  else if (!ta && tb)
    c->noalias() += alpha * ma * mb.transpose();
  else if (ta && !tb)
    c->noalias() += alpha * ma.transpose() * mb;
  else
    c->noalias() += alpha * ma.transpose() * mb.transpose();
}

#ifdef DEHP_HAVE_OPENBLAS
std::atomic<int> blas_threads{1};
// Applies the requested OpenBLAS thread count (1 unless SetBlasThreads said
// otherwise) before the first call.
void PinBlasThreads() {
  static const bool pinned = [] {
    openblas_set_num_threads(blas_threads.load());
    return true;
  }();
  (void)pinned;
}

// Below this many multiply-adds Eigen's kernels beat the BLAS call overhead;
// measured with `dehp bench gemm` (see README).
constexpr double kBlasMinFlops = 64.0 * 64.0 * 64.0;

bool UseBlas(int m, int n, int k) {
  switch (g_backend.load(std::memory_order_relaxed)) {
    case GemmBackend::kEigen:
      return false;
    case GemmBackend::kBlas:
      return true;
    case GemmBackend::kAuto:
      break;
  }
  return static_cast<double>(m) * n * k >= kBlasMinFlops;
}
#endif

}  // namespace

void SetGemmBackend(GemmBackend backend) { g_backend.store(backend); }
GemmBackend GetGemmBackend() { return g_backend.load(); }

bool HaveBlas() {
#ifdef DEHP_HAVE_OPENBLAS
  return true;
#else
  return false;
#endif
}

template <>
void Gemm<double>(ConstView<double> a, bool ta, ConstView<double> b, bool tb, double alpha,
                  double beta, Matrix<double>* c) {
  const int m = ta ? a.cols : a.rows;
  const int n = tb ? b.rows : b.cols;
  if (beta == 0.0) c->resize(m, n);
  EigenGemm(a, ta, b, tb, alpha, beta, c);
}

template <>
void Gemm<float>(ConstView<float> a, bool ta, ConstView<float> b, bool tb, float alpha, float beta,
                 Matrix<float>* c) {
  const int m = ta ? a.cols : a.rows;
  const int k = ta ? a.rows : a.cols;
  const int n = tb ? b.rows : b.cols;
  if (beta == 0.0f) c->resize(m, n);
#ifdef DEHP_HAVE_OPENBLAS
  if (UseBlas(m, n, k)) {
    PinBlasThreads();
    if (m == 1 && !ta) {
      // y(1, N) = x(1, K) op(B): one matrix-vector product.
      cblas_sgemv(CblasRowMajor, tb ? CblasNoTrans : CblasTrans, b.rows, b.cols, alpha, b.data,
                  b.ld, a.data, 1, beta, c->data(), 1);
      return;
    }
    cblas_sgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, m, n,
                k, alpha, a.data, a.ld, b.data, b.ld, beta, c->data(), static_cast<int>(c->cols()));
    return;
  }
#endif
  (void)k;
  EigenGemm(a, ta, b, tb, alpha, beta, c);
}

void SetBlasThreads(int n) {
#ifdef DEHP_HAVE_OPENBLAS
  blas_threads.store(n < 1 ? 1 : n);
  openblas_set_num_threads(n < 1 ? 1 : n);
#else
  (void)n;
#endif
}

}  // namespace dehp::nn
