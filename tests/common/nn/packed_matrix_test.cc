// The packed small-batch kernels (AVX-512 and AVX2 + FMA) compute the same
// products as Gemm for every tile remainder (batch 1..17) and panel
// remainder (N % 32 != 0), and the same bits as each other.
#include "common/nn/packed_matrix.h"

#include <vector>

#include "gtest/gtest.h"

namespace dehp::nn {
namespace {

// The packed kernels this CPU runs; every test below runs on each.
std::vector<PackedKernel> Kernels() {
  std::vector<PackedKernel> out;
  for (PackedKernel k : {PackedKernel::kAvx512, PackedKernel::kAvx2}) {
    if (PackedMatrix::Supports(k)) out.push_back(k);
  }
  return out;
}

class KernelScope {
 public:
  explicit KernelScope(PackedKernel k) { EXPECT_TRUE(PackedMatrix::SetKernel(k)); }
  ~KernelScope() { PackedMatrix::SetKernel(PackedKernel::kAuto); }
};

TEST(PackedMatrixTest, AvailableWhereverAvx2Is) {
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
    GTEST_SKIP() << "no AVX2 + FMA on this CPU: the plain path only";
  }
  EXPECT_TRUE(PackedMatrix::KernelAvailable());
  EXPECT_TRUE(PackedMatrix::Supports(PackedKernel::kAvx2));
  EXPECT_EQ(PackedMatrix::Supports(PackedKernel::kAvx512),
            static_cast<bool>(__builtin_cpu_supports("avx512f")));
  EXPECT_NE(PackedMatrix::ActiveKernel(), PackedKernel::kPlain);
}

TEST(PackedMatrixTest, MatchesPlainProductForAllRemainders) {
  if (Kernels().empty()) GTEST_SKIP() << "no AVX2 on this CPU: fallback only";
  for (PackedKernel kernel : Kernels()) {
    KernelScope scope(kernel);
    ASSERT_EQ(PackedMatrix::ActiveKernel(), kernel);
    for (int n : {1, 8, 9, 16, 17, 31, 33, 112}) {
      for (int k : {1, 7, 64}) {
        MatrixF w = MatrixF::Random(n, k);
        PackedMatrix packed(View(w));
        for (int b = 1; b <= 17; ++b) {
          MatrixF x = MatrixF::Random(b, k);
          MatrixF y;
          packed.MultiplyTransposed(View(x), false, &y);
          const MatrixF want = x * w.transpose();
          ASSERT_LT((y - want).cwiseAbs().maxCoeff(), 1e-4)
              << PackedKernelName(kernel) << " n=" << n << " k=" << k << " b=" << b;
          MatrixF acc = MatrixF::Ones(b, n);
          packed.MultiplyTransposed(View(x), true, &acc);
          ASSERT_LT((acc - want - MatrixF::Ones(b, n)).cwiseAbs().maxCoeff(), 1e-4)
              << PackedKernelName(kernel);
        }
      }
    }
  }
}

TEST(PackedMatrixTest, Avx2AndAvx512GiveTheSameBits) {
  if (!PackedMatrix::Supports(PackedKernel::kAvx512)) {
    GTEST_SKIP() << "no AVX-512 on this CPU: nothing to compare the AVX2 kernel with";
  }
  for (int n : {5, 32, 70, 257}) {
    MatrixF w = MatrixF::Random(n, 93);
    PackedMatrix packed(View(w));
    for (int b : {1, 2, 5, 6, 7, 13, 64}) {
      MatrixF x = MatrixF::Random(b, 93), y512, y2;
      {
        KernelScope scope(PackedKernel::kAvx512);
        packed.MultiplyTransposed(View(x), false, &y512);
      }
      {
        KernelScope scope(PackedKernel::kAvx2);
        packed.MultiplyTransposed(View(x), false, &y2);
      }
      ASSERT_EQ(y512, y2) << "n=" << n << " b=" << b;
    }
  }
}

TEST(PackedMatrixTest, PacksStridedColumnBlocks) {
  MatrixF w = MatrixF::Random(40, 30);
  PackedMatrix packed(ColBlock(w, 5, 12));
  EXPECT_EQ(packed.rows(), 40);
  EXPECT_EQ(packed.cols(), 12);
  MatrixF x = MatrixF::Random(9, 12), y;
  packed.MultiplyTransposed(View(x), false, &y);
  EXPECT_LT((y - x * w.middleCols(5, 12).transpose()).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(PackedMatrixTest, RowsDoNotDependOnBatchNeighbours) {
  if (Kernels().empty()) GTEST_SKIP() << "no AVX2 on this CPU";
  // Bit-identical rows whatever the batch size: the determinism that sharded
  // sampling relies on.
  for (PackedKernel kernel : Kernels()) {
    KernelScope scope(kernel);
    MatrixF w = MatrixF::Random(70, 50);
    PackedMatrix packed(View(w));
    MatrixF big = MatrixF::Random(13, 50), y_big, y_one;
    packed.MultiplyTransposed(View(big), false, &y_big);
    for (int r = 0; r < 13; ++r) {
      MatrixF one = big.row(r);
      packed.MultiplyTransposed(View(one), false, &y_one);
      ASSERT_EQ(y_one, y_big.row(r)) << PackedKernelName(kernel) << " row " << r;
    }
  }
}

TEST(PackedMatrixTest, RefusesAKernelTheCpuLacks) {
  if (PackedMatrix::Supports(PackedKernel::kAvx512)) GTEST_SKIP() << "this CPU has AVX-512";
  const PackedKernel before = PackedMatrix::ActiveKernel();
  EXPECT_FALSE(PackedMatrix::SetKernel(PackedKernel::kAvx512));
  EXPECT_EQ(PackedMatrix::ActiveKernel(), before);
}

}  // namespace
}  // namespace dehp::nn
