#include "common/dehp/categorical.h"

#include <cmath>

namespace dehp {

template <typename T>
void LogSoftmax(const nn::Matrix<T>& logits, nn::Matrix<T>* logp) {
  logp->resize(logits.rows(), logits.cols());
  for (Eigen::Index r = 0; r < logits.rows(); ++r) {
    const T mx = logits.row(r).maxCoeff();
    const T lse = mx + std::log((logits.row(r).array() - mx).exp().sum());
    logp->row(r).array() = logits.row(r).array() - lse;
  }
}

template <typename T>
int SampleCategorical(const nn::Matrix<T>& logp, Eigen::Index row, Rng* rng) {
  const double u = rng->Uniform();
  double cum = 0.0;
  const Eigen::Index n = logp.cols();
  for (Eigen::Index i = 0; i < n; ++i) {
    cum += std::exp(static_cast<double>(logp(row, i)));
    if (u < cum) return static_cast<int>(i);
  }
  // Rounding left cum slightly below 1: take the last category with mass.
  for (Eigen::Index i = n - 1; i > 0; --i) {
    if (std::isfinite(static_cast<double>(logp(row, i)))) return static_cast<int>(i);
  }
  return 0;
}

template <typename T>
int ModeCategorical(const nn::Matrix<T>& logp, Eigen::Index row) {
  Eigen::Index best;
  logp.row(row).maxCoeff(&best);
  return static_cast<int>(best);
}

template <typename T>
double EntropyCategorical(const nn::Matrix<T>& logp, Eigen::Index row) {
  double h = 0.0;
  for (Eigen::Index i = 0; i < logp.cols(); ++i) {
    const double lp = logp(row, i);
    if (std::isfinite(lp)) h -= std::exp(lp) * lp;
  }
  return h;
}

template void LogSoftmax<float>(const nn::MatrixF&, nn::MatrixF*);
template void LogSoftmax<double>(const nn::MatrixD&, nn::MatrixD*);
template int SampleCategorical<float>(const nn::MatrixF&, Eigen::Index, Rng*);
template int SampleCategorical<double>(const nn::MatrixD&, Eigen::Index, Rng*);
template int ModeCategorical<float>(const nn::MatrixF&, Eigen::Index);
template int ModeCategorical<double>(const nn::MatrixD&, Eigen::Index);
template double EntropyCategorical<float>(const nn::MatrixF&, Eigen::Index);
template double EntropyCategorical<double>(const nn::MatrixD&, Eigen::Index);

}  // namespace dehp
