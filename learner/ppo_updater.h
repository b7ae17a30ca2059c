// One learning iteration of DEHP on a batch of chunk transitions: critic
// cross-entropy against two-hot return targets and clipped-PPO updates of
// the horizon head, over epochs x shuffled minibatches, with AdamW and
// global gradient-norm clipping. During the first critic_warmup_iterations
// only the critic moves (paper: critic warm start).
#ifndef DEHP_LEARNER_PPO_UPDATER_H_
#define DEHP_LEARNER_PPO_UPDATER_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "common/dehp/distributional_critic.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/nn/adamw.h"
#include "common/rng.h"
#include "dehp/v1/dehp.pb.h"

namespace dehp {

// Fills the paper's defaults and checks ranges; errors name the field.
absl::StatusOr<v1::PpoConfig> ResolvePpoConfig(const v1::PpoConfig& config);

struct ChunkBatch {
  nn::MatrixF head_input;          // (N, obs + H*A): normalised obs and chunk
  nn::MatrixF critic_obs;          // (N, obs) normalised
  std::vector<int> horizons;       // sampled h in 1..H
  std::vector<double> logp_old;    // log pi_len_old(h | s, a)
  std::vector<double> advantages;  // A_k (step-discounted GAE)
  std::vector<double> returns;     // V_old + A_k
  std::vector<double> values_old;  // V_old(s_k), for explained variance

  int size() const { return static_cast<int>(horizons.size()); }
};

struct UpdateStats {
  bool head_updated = false;
  int epochs = 0;  // head epochs run before any KL early stop
  double policy_loss = 0.0;
  double value_loss = 0.0;
  double entropy = 0.0;
  double approx_kl = 0.0;
  double clip_fraction = 0.0;
  double explained_variance = 0.0;
  double head_grad_norm = 0.0;
  // Optimizer steps (critic or head) not applied because their loss or
  // gradient was not finite; the weights and Adam moments are untouched.
  int skipped_steps = 0;
};

class PpoUpdater {
 public:
  // head and critic must outlive the updater.
  static absl::StatusOr<std::unique_ptr<PpoUpdater>> Create(ExecutionHorizonHead<float>* head,
                                                            DistributionalCritic<float>* critic,
                                                            const v1::PpoConfig& config);

  // `iteration` counts from 0; rng shuffles minibatches.
  UpdateStats Update(const ChunkBatch& batch, int iteration, Rng* rng);

  const v1::PpoConfig& config() const { return config_; }
  nn::AdamW<float>& head_optimizer() { return *head_opt_; }
  nn::AdamW<float>& critic_optimizer() { return *critic_opt_; }

 private:
  PpoUpdater(ExecutionHorizonHead<float>* head, DistributionalCritic<float>* critic,
             const v1::PpoConfig& config);

  ExecutionHorizonHead<float>* head_;
  DistributionalCritic<float>* critic_;
  v1::PpoConfig config_;
  std::unique_ptr<nn::AdamW<float>> head_opt_;
  std::unique_ptr<nn::AdamW<float>> critic_opt_;
};

}  // namespace dehp

#endif  // DEHP_LEARNER_PPO_UPDATER_H_
