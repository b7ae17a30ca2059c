#include "learner/ppo_loss.h"

#include <cmath>

#include "common/dehp/categorical.h"

namespace dehp {

template <typename T>
PpoLossStats PpoLossAndGrad(const nn::Matrix<T>& logits, const std::vector<int>& horizons,
                            const std::vector<double>& logp_old,
                            const std::vector<double>& advantages, double clip_epsilon,
                            double entropy_coef, nn::Matrix<T>* dlogits) {
  const Eigen::Index batch = logits.rows();
  const Eigen::Index n = logits.cols();
  nn::Matrix<T> logp;
  LogSoftmax(logits, &logp);
  dlogits->setZero(batch, n);
  PpoLossStats st;
  const double inv_b = 1.0 / static_cast<double>(batch);
  for (Eigen::Index r = 0; r < batch; ++r) {
    const int a = horizons[r] - 1;
    const double lp = logp(r, a);
    const double ratio = std::exp(lp - logp_old[r]);
    const double adv = advantages[r];
    const double clipped = std::clamp(ratio, 1.0 - clip_epsilon, 1.0 + clip_epsilon);
    const double unclipped_obj = ratio * adv;
    const double clipped_obj = clipped * adv;
    st.policy_loss -= std::min(unclipped_obj, clipped_obj) * inv_b;
    st.approx_kl += ((ratio - 1.0) - (lp - logp_old[r])) * inv_b;
    if (std::abs(ratio - 1.0) > clip_epsilon) st.clip_fraction += inv_b;
    // The gradient flows only through the branch that is the minimum and
    // not clipped: d(-rho A)/dz = -A rho (onehot(a) - p).
    const bool active = unclipped_obj <= clipped_obj;
    const double g = active ? -adv * ratio * inv_b : 0.0;
    const double entropy = EntropyCategorical(logp, r);
    st.entropy += entropy * inv_b;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double p = std::exp(static_cast<double>(logp(r, i)));
      double d = g * ((i == a ? 1.0 : 0.0) - p);
      // d(-c H)/dz_i = c p_i (log p_i + H)
      if (entropy_coef != 0.0) d += entropy_coef * inv_b * p * (logp(r, i) + entropy);
      (*dlogits)(r, i) = static_cast<T>(d);
    }
  }
  st.loss = st.policy_loss - entropy_coef * st.entropy;
  return st;
}

template PpoLossStats PpoLossAndGrad<float>(const nn::MatrixF&, const std::vector<int>&,
                                            const std::vector<double>&, const std::vector<double>&,
                                            double, double, nn::MatrixF*);
template PpoLossStats PpoLossAndGrad<double>(const nn::MatrixD&, const std::vector<int>&,
                                             const std::vector<double>&, const std::vector<double>&,
                                             double, double, nn::MatrixD*);

}  // namespace dehp
