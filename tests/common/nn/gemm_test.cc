// Both float GEMM backends (Eigen, OpenBLAS) compute the same products,
// including strided column blocks and every transpose combination.
#include "common/nn/gemm.h"

#include "gtest/gtest.h"

namespace dehp::nn {
namespace {

class GemmTest : public ::testing::TestWithParam<GemmBackend> {
 protected:
  void TearDown() override { SetGemmBackend(GemmBackend::kAuto); }
};

TEST_P(GemmTest, MatchesNaiveProductForAllTransposes) {
  SetGemmBackend(GetParam());
  for (int m : {1, 3, 70}) {
    const int k = 65, n = 66;
    for (int ta = 0; ta < 2; ++ta) {
      for (int tb = 0; tb < 2; ++tb) {
        MatrixF a = ta ? MatrixF::Random(k, m) : MatrixF::Random(m, k);
        MatrixF b = tb ? MatrixF::Random(n, k) : MatrixF::Random(k, n);
        MatrixF c = MatrixF::Random(m, n);
        const MatrixD ad = a.cast<double>(), bd = b.cast<double>();
        const MatrixD want =
            2.0 * (ta ? MatrixD(ad.transpose()) : ad) * (tb ? MatrixD(bd.transpose()) : bd) +
            0.5 * c.cast<double>();
        Gemm<float>(View(a), ta, View(b), tb, 2.0f, 0.5f, &c);
        EXPECT_LT((c.cast<double>() - want).cwiseAbs().maxCoeff(), 1e-3)
            << "m=" << m << " ta=" << ta << " tb=" << tb;
      }
    }
  }
}

TEST_P(GemmTest, ReadsStridedColumnBlocks) {
  SetGemmBackend(GetParam());
  MatrixF x = MatrixF::Random(5, 20);
  MatrixF w = MatrixF::Random(8, 20);
  MatrixF y;
  Gemm<float>(ColBlock(x, 4, 10), false, ColBlock(w, 4, 10), true, 1.0f, 0.0f, &y);
  const MatrixF want = x.middleCols(4, 10) * w.middleCols(4, 10).transpose();
  EXPECT_LT((y - want).cwiseAbs().maxCoeff(), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(Backends, GemmTest,
                         ::testing::Values(GemmBackend::kEigen, GemmBackend::kBlas,
                                           GemmBackend::kAuto),
                         [](const ::testing::TestParamInfo<GemmBackend>& info) {
                           switch (info.param) {
                             case GemmBackend::kEigen:
                               return std::string("Eigen");
                             case GemmBackend::kBlas:
                               return std::string("Blas");
                             case GemmBackend::kAuto:
                               break;
                           }
                           return std::string("Auto");
                         });

}  // namespace
}  // namespace dehp::nn
