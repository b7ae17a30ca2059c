#include "common/nn/packed_matrix.h"

#include <immintrin.h>

#include <algorithm>
#include <cstring>

namespace dehp::nn {
namespace {

constexpr int kPanel = 32;  // output columns per panel (two 16-column halves)
constexpr int kHalf = 16;   // columns per half; a half is K rows of 16 floats, contiguous
constexpr int kRows = 8;    // batch rows per micro-tile

#define DEHP_AVX512 __attribute__((target("avx512f")))
#define DEHP_AVX2 __attribute__((target("avx2,fma")))
constexpr int kRowsAvx2 = 6;  // 6 rows x 16 outputs: 12 accumulators of 16 ymm registers

// y[r, 0:valid] (+)= sum_k x[r, k] * panel[k, 0:valid] for r < MR. The
// panel's halves lie one after the other: columns 0-15 of row k at
// panel[16 k], columns 16-31 at panel[16 (K + k)].
template <int MR>
DEHP_AVX512 void Tile(const float* x, int ldx, const float* panel, int k, float* y, int ldy,
                      int valid, bool accumulate) {
  const __mmask16 m0 = valid >= 16 ? 0xFFFF : static_cast<__mmask16>((1u << valid) - 1);
  const int rest = valid - 16;
  const __mmask16 m1 =
      rest >= 16 ? 0xFFFF : (rest <= 0 ? 0 : static_cast<__mmask16>((1u << rest) - 1));
  const float* hi = panel + static_cast<size_t>(k) * kHalf;
  __m512 acc0[MR], acc1[MR];
#pragma GCC unroll 8
  for (int r = 0; r < MR; ++r) {
    acc0[r] = accumulate ? _mm512_maskz_loadu_ps(m0, y + r * ldy) : _mm512_setzero_ps();
    acc1[r] = accumulate ? _mm512_maskz_loadu_ps(m1, y + r * ldy + 16) : _mm512_setzero_ps();
  }
  for (int kk = 0; kk < k; ++kk) {
    const __m512 w0 = _mm512_load_ps(panel + kk * kHalf);
    const __m512 w1 = _mm512_load_ps(hi + kk * kHalf);
#pragma GCC unroll 8
    for (int r = 0; r < MR; ++r) {
      const __m512 xb = _mm512_set1_ps(x[r * ldx + kk]);
      acc0[r] = _mm512_fmadd_ps(xb, w0, acc0[r]);
      acc1[r] = _mm512_fmadd_ps(xb, w1, acc1[r]);
    }
  }
#pragma GCC unroll 8
  for (int r = 0; r < MR; ++r) {
    _mm512_mask_storeu_ps(y + r * ldy, m0, acc0[r]);
    _mm512_mask_storeu_ps(y + r * ldy + 16, m1, acc1[r]);
  }
}

using TileFn = void (*)(const float*, int, const float*, int, float*, int, int, bool);
const TileFn kTiles[kRows + 1] = {nullptr,  &Tile<1>, &Tile<2>, &Tile<3>, &Tile<4>,
                                  &Tile<5>, &Tile<6>, &Tile<7>, &Tile<8>};

// The AVX2 + FMA sibling: one half panel (16 of its 32 columns, K rows of
// 16 floats one after the other), MR <= 6 batch rows. Each output is the same
// chain of FMAs over k as in Tile, so both kernels give bit-identical
// results. The half is read as one sequential stream. Until 2026-12-21 the
// halves were interleaved (rows 32 floats apart), so each pass over a half
// pulled the other half's cache lines through too; the sequential layout gave
// 1.3-2.9x the `[1024]x3` chunks/s at batch 1-256 and 1.1-1.6x `[512]x3`'s
// (results/bench/policy_avx2_layout_2026-12-21.txt). Full halves load and
// store y without masks.
template <int MR>
DEHP_AVX2 void TileAvx2(const float* x, int ldx, const float* half, int k, float* y, int ldy,
                        int valid, bool accumulate) {
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i m0 = _mm256_cmpgt_epi32(_mm256_set1_epi32(valid), lane);
  const __m256i m1 = _mm256_cmpgt_epi32(_mm256_set1_epi32(valid - 8), lane);
  const bool full = valid == kHalf;
  __m256 acc0[MR], acc1[MR];
#pragma GCC unroll 8
  for (int r = 0; r < MR; ++r) {
    if (!accumulate) {
      acc0[r] = _mm256_setzero_ps();
      acc1[r] = _mm256_setzero_ps();
    } else if (full) {
      acc0[r] = _mm256_loadu_ps(y + r * ldy);
      acc1[r] = _mm256_loadu_ps(y + r * ldy + 8);
    } else {
      acc0[r] = _mm256_maskload_ps(y + r * ldy, m0);
      acc1[r] = _mm256_maskload_ps(y + r * ldy + 8, m1);
    }
  }
  for (int kk = 0; kk < k; ++kk) {
    const __m256 w0 = _mm256_load_ps(half + kk * kHalf);
    const __m256 w1 = _mm256_load_ps(half + kk * kHalf + 8);
#pragma GCC unroll 8
    for (int r = 0; r < MR; ++r) {
      const __m256 xb = _mm256_broadcast_ss(x + r * ldx + kk);
      acc0[r] = _mm256_fmadd_ps(xb, w0, acc0[r]);
      acc1[r] = _mm256_fmadd_ps(xb, w1, acc1[r]);
    }
  }
#pragma GCC unroll 8
  for (int r = 0; r < MR; ++r) {
    if (full) {
      _mm256_storeu_ps(y + r * ldy, acc0[r]);
      _mm256_storeu_ps(y + r * ldy + 8, acc1[r]);
    } else {
      _mm256_maskstore_ps(y + r * ldy, m0, acc0[r]);
      _mm256_maskstore_ps(y + r * ldy + 8, m1, acc1[r]);
    }
  }
}

const TileFn kTilesAvx2[kRowsAvx2 + 1] = {nullptr,      &TileAvx2<1>, &TileAvx2<2>, &TileAvx2<3>,
                                          &TileAvx2<4>, &TileAvx2<5>, &TileAvx2<6>};

// Rows of tile t when `batch` rows are cut into `tiles` tiles of near-equal
// size (e.g. 8 rows -> 4 + 4, not 6 + 2): a small remainder tile has too few
// independent accumulators to hide the FMA latency.
int EvenTile(int batch, int tiles, int t) { return batch / tiles + (t < batch % tiles ? 1 : 0); }

PackedKernel g_forced = PackedKernel::kAuto;

PackedKernel Detect() {
  if (__builtin_cpu_supports("avx512f")) return PackedKernel::kAvx512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return PackedKernel::kAvx2;
  return PackedKernel::kPlain;
}

}  // namespace

bool PackedMatrix::KernelAvailable() { return BestKernel() != PackedKernel::kPlain; }

PackedKernel PackedMatrix::BestKernel() {
  static const PackedKernel best = Detect();
  return best;
}

bool PackedMatrix::Supports(PackedKernel kernel) {
  switch (kernel) {
    case PackedKernel::kAuto:
    case PackedKernel::kPlain:
      return true;
    case PackedKernel::kAvx2:
      return BestKernel() != PackedKernel::kPlain;  // AVX-512 CPUs have AVX2 and FMA
    case PackedKernel::kAvx512:
      return BestKernel() == PackedKernel::kAvx512;
  }
  return false;
}

bool PackedMatrix::SetKernel(PackedKernel kernel) {
  if (!Supports(kernel)) return false;
  g_forced = kernel;
  return true;
}

PackedKernel PackedMatrix::ActiveKernel() {
  if (GetGemmBackend() != GemmBackend::kAuto) return PackedKernel::kPlain;
  return g_forced == PackedKernel::kAuto ? BestKernel() : g_forced;
}

const char* PackedKernelName(PackedKernel kernel) {
  switch (kernel) {
    case PackedKernel::kAuto:
      return "auto";
    case PackedKernel::kAvx512:
      return "avx512";
    case PackedKernel::kAvx2:
      return "avx2";
    case PackedKernel::kPlain:
      return "plain";
  }
  return "?";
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
    for (int h = 0; h < 2; ++h) {
      for (int kk = 0; kk < k_; ++kk) {
        float* dst = base + ((static_cast<size_t>(p) * 2 + h) * k_ + kk) * kHalf;
        const int c0 = p * kPanel + h * kHalf;
        for (int c = 0; c < kHalf && c0 + c < n_; ++c) dst[c] = w.data[(c0 + c) * w.ld + kk];
      }
    }
  }
}

void PackedMatrix::MultiplyTransposed(ConstView<float> x, bool accumulate, MatrixF* y) const {
  const int batch = x.rows;
  if (!accumulate) y->resize(batch, n_);
  // The packed kernels beat OpenBLAS at every batch from 1 to 256 on the
  // [1024]x3 and [512]x3 policies (`dehp bench policy`); forcing a GEMM
  // backend (tests, benchmarks) or a CPU without AVX2 takes the plain path.
  const PackedKernel kernel = ActiveKernel();
  if (kernel == PackedKernel::kPlain || batch == 0) {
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
    float* y_panel = y->data() + p * kPanel;
    if (kernel == PackedKernel::kAvx512) {
      const int tiles = (batch + kRows - 1) / kRows;
      for (int t = 0, r0 = 0; t < tiles; ++t) {
        const int mr = EvenTile(batch, tiles, t);
        kTiles[mr](x.data + static_cast<size_t>(r0) * x.ld, x.ld, panel, k_,
                   y_panel + static_cast<size_t>(r0) * ldy, ldy, valid, accumulate);
        r0 += mr;
      }
      continue;
    }
    const int tiles = (batch + kRowsAvx2 - 1) / kRowsAvx2;
    for (int h = 0; h < 2 && 16 * h < valid; ++h) {
      for (int t = 0, r0 = 0; t < tiles; ++t) {
        const int mr = EvenTile(batch, tiles, t);
        kTilesAvx2[mr](x.data + static_cast<size_t>(r0) * x.ld, x.ld,
                       panel + static_cast<size_t>(h) * k_ * kHalf, k_,
                       y_panel + static_cast<size_t>(r0) * ldy + 16 * h, ldy,
                       std::min(16, valid - 16 * h), accumulate);
        r0 += mr;
      }
    }
  }
}

}  // namespace dehp::nn
