// The packed small-batch kernel computes the same products as Gemm for
// every tile remainder (batch 1..17) and panel remainder (N % 32 != 0).
#include "common/nn/packed_matrix.h"

#include "gtest/gtest.h"

namespace dehp::nn {
namespace {

TEST(PackedMatrixTest, MatchesPlainProductForAllRemainders) {
  if (!PackedMatrix::KernelAvailable()) GTEST_SKIP() << "no AVX-512 on this CPU: fallback only";
  for (int n : {1, 16, 31, 33, 112}) {
    for (int k : {1, 7, 64}) {
      MatrixF w = MatrixF::Random(n, k);
      PackedMatrix packed(View(w));
      for (int b = 1; b <= 17; ++b) {
        MatrixF x = MatrixF::Random(b, k);
        MatrixF y;
        packed.MultiplyTransposed(View(x), false, &y);
        const MatrixF want = x * w.transpose();
        ASSERT_LT((y - want).cwiseAbs().maxCoeff(), 1e-4) << "n=" << n << " k=" << k << " b=" << b;
        MatrixF acc = MatrixF::Ones(b, n);
        packed.MultiplyTransposed(View(x), true, &acc);
        ASSERT_LT((acc - want - MatrixF::Ones(b, n)).cwiseAbs().maxCoeff(), 1e-4);
      }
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
  if (!PackedMatrix::KernelAvailable()) GTEST_SKIP() << "no AVX-512 on this CPU";
  // Bit-identical rows whatever the batch size: the determinism that sharded
  // sampling relies on.
  MatrixF w = MatrixF::Random(70, 50);
  PackedMatrix packed(View(w));
  MatrixF big = MatrixF::Random(13, 50), y_big, y_one;
  packed.MultiplyTransposed(View(big), false, &y_big);
  for (int r = 0; r < 13; ++r) {
    MatrixF one = big.row(r);
    packed.MultiplyTransposed(View(one), false, &y_one);
    ASSERT_EQ(y_one, y_big.row(r)) << "row " << r;
  }
}

}  // namespace
}  // namespace dehp::nn
