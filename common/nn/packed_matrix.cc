#include "common/nn/packed_matrix.h"

#include <immintrin.h>

#include <algorithm>
#include <cstring>

namespace dehp::nn {
namespace {

constexpr int kPanel = 32;  // output columns per panel (two 16-float vectors)
constexpr int kRows = 8;    // batch rows per micro-tile

#define DEHP_AVX512 __attribute__((target("avx512f")))

// y[r, 0:valid] (+)= sum_k x[r, k] * panel[k, 0:valid] for r < MR.
template <int MR>
DEHP_AVX512 void Tile(const float* x, int ldx, const float* panel, int k, float* y, int ldy,
                      int valid, bool accumulate) {
  const __mmask16 m0 = valid >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << valid) - 1);
  const int rest = valid - 16;
  const __mmask16 m1 =
      rest >= 16 ? 0xFFFF : (rest <= 0 ? 0 : static_cast<__mmask16>((1u << rest) - 1));
  __m512 acc0[MR], acc1[MR];
  for (int r = 0; r < MR; ++r) {
    acc0[r] = accumulate ? _mm512_maskz_loadu_ps(m0, y + r * ldy) : _mm512_setzero_ps();
    acc1[r] = accumulate ? _mm512_maskz_loadu_ps(m1, y + r * ldy + 16) : _mm512_setzero_ps();
  }
  for (int kk = 0; kk < k; ++kk) {
    const __m512 w0 = _mm512_load_ps(panel + kk * kPanel);
    const __m512 w1 = _mm512_load_ps(panel + kk * kPanel + 16);
    for (int r = 0; r < MR; ++r) {
      const __m512 xb = _mm512_set1_ps(x[r * ldx + kk]);
      acc0[r] = _mm512_fmadd_ps(xb, w0, acc0[r]);
      acc1[r] = _mm512_fmadd_ps(xb, w1, acc1[r]);
    }
  }
  for (int r = 0; r < MR; ++r) {
    _mm512_mask_storeu_ps(y + r * ldy, m0, acc0[r]);
    _mm512_mask_storeu_ps(y + r * ldy + 16, m1, acc1[r]);
  }
}

using TileFn = void (*)(const float*, int, const float*, int, float*, int, int, bool);
const TileFn kTiles[kRows + 1] = {nullptr,  &Tile<1>, &Tile<2>, &Tile<3>, &Tile<4>,
                                  &Tile<5>, &Tile<6>, &Tile<7>, &Tile<8>};

}  // namespace

bool PackedMatrix::KernelAvailable() {
  static const bool available = __builtin_cpu_supports("avx512f");
  return available;
}

PackedMatrix::PackedMatrix(ConstView<float> w) : n_(w.rows), k_(w.cols) {
  plain_.resize(n_, k_);
  for (int r = 0; r < n_; ++r) std::memcpy(plain_.row(r).data(), w.data + r * w.ld, k_ * 4);
  const int num_panels = (n_ + kPanel - 1) / kPanel;
  // One extra panel's worth of slack lets the start be rounded to 64 bytes.
  panels_.assign(static_cast<size_t>(num_panels) * k_ * kPanel + 16, 0.0f);
  float* base = panels_.data();
  while (reinterpret_cast<uintptr_t>(base) % 64 != 0) ++base;
  for (int p = 0; p < num_panels; ++p) {
    for (int kk = 0; kk < k_; ++kk) {
      float* dst = base + (static_cast<size_t>(p) * k_ + kk) * kPanel;
      for (int c = 0; c < kPanel && p * kPanel + c < n_; ++c)
        dst[c] = w.data[(p * kPanel + c) * w.ld + kk];
    }
  }
}

void PackedMatrix::MultiplyTransposed(ConstView<float> x, bool accumulate, MatrixF* y) const {
  const int batch = x.rows;
  if (!accumulate) y->resize(batch, n_);
  // The packed kernel beat OpenBLAS at every batch from 1 to 256 on the
  // [1024]x3 and [512]x3 policies (`dehp bench policy`); forcing a backend
  // (tests, benchmarks) or a CPU without AVX-512 takes the plain path.
  if (!KernelAvailable() || batch == 0 || GetGemmBackend() != GemmBackend::kAuto) {
    Gemm<float>(x, false, View(plain_), true, 1.0f, accumulate ? 1.0f : 0.0f, y);
    return;
  }
  const float* base = panels_.data();
  while (reinterpret_cast<uintptr_t>(base) % 64 != 0) ++base;
  const int num_panels = (n_ + kPanel - 1) / kPanel;
  const int ldy = static_cast<int>(y->cols());
  for (int p = 0; p < num_panels; ++p) {
    const float* panel = base + static_cast<size_t>(p) * k_ * kPanel;
    const int valid = std::min(kPanel, n_ - p * kPanel);
    for (int r0 = 0; r0 < batch; r0 += kRows) {
      const int mr = std::min(kRows, batch - r0);
      kTiles[mr](x.data + static_cast<size_t>(r0) * x.ld, x.ld, panel, k_,
                 y->data() + static_cast<size_t>(r0) * ldy + p * kPanel, ldy, valid, accumulate);
    }
  }
}

}  // namespace dehp::nn
