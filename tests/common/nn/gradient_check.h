// Central finite-difference checks of analytic gradients, in double.
#ifndef DEHP_TESTS_COMMON_NN_GRADIENT_CHECK_H_
#define DEHP_TESTS_COMMON_NN_GRADIENT_CHECK_H_

#include <cmath>
#include <functional>

#include "common/nn/tensor.h"
#include "common/rng.h"

namespace dehp::nn {

inline MatrixD RandomMatrix(int rows, int cols, Rng* rng, double scale = 1.0) {
  MatrixD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * rng->Normal();
  return m;
}

// Largest |analytic - numeric| / max(1, |numeric|) over every entry of x,
// where numeric = (f(x + h e_i) - f(x - h e_i)) / 2h.
inline double MaxGradientError(MatrixD* x, const MatrixD& analytic,
                               const std::function<double()>& f, double h = 1e-6) {
  double worst = 0.0;
  for (Eigen::Index i = 0; i < x->size(); ++i) {
    const double saved = x->data()[i];
    x->data()[i] = saved + h;
    const double up = f();
    x->data()[i] = saved - h;
    const double down = f();
    x->data()[i] = saved;
    const double numeric = (up - down) / (2.0 * h);
    worst =
        std::max(worst, std::abs(analytic.data()[i] - numeric) / std::max(1.0, std::abs(numeric)));
  }
  return worst;
}

}  // namespace dehp::nn

#endif  // DEHP_TESTS_COMMON_NN_GRADIENT_CHECK_H_
