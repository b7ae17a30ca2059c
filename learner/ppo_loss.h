// The clipped PPO surrogate for the execution-horizon head (paper eq. for
// L^PPO): the ratio is of head probabilities only, the base policy being
// frozen,
//   rho_k = pi_len(h_k | s_k, a_k) / pi_len_old(h_k | s_k, a_k)
//   L = -mean_k min(rho_k A_k, clip(rho_k, 1 - eps, 1 + eps) A_k)
//       - entropy_coef * mean_k H(pi_len(. | s_k, a_k)).
#ifndef DEHP_LEARNER_PPO_LOSS_H_
#define DEHP_LEARNER_PPO_LOSS_H_

#include <vector>

#include "common/nn/tensor.h"

namespace dehp {

struct PpoLossStats {
  double loss = 0.0;           // total, as minimised
  double policy_loss = 0.0;    // the clipped-surrogate part
  double entropy = 0.0;        // mean entropy
  double approx_kl = 0.0;      // mean (rho - 1) - log rho
  double clip_fraction = 0.0;  // share of samples with |rho - 1| > eps
};

// logits (B, H) of the current head; horizons in 1..H; logp_old and
// advantages have B entries. Writes dL/dlogits (B, H).
template <typename T>
PpoLossStats PpoLossAndGrad(const nn::Matrix<T>& logits, const std::vector<int>& horizons,
                            const std::vector<double>& logp_old,
                            const std::vector<double>& advantages, double clip_epsilon,
                            double entropy_coef, nn::Matrix<T>* dlogits);

}  // namespace dehp

#endif  // DEHP_LEARNER_PPO_LOSS_H_
