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
#include "common/nn/mlp.h"
#include "common/rng.h"
#include "common/thread_pool.h"
#include "dehp/v1/dehp.pb.h"
#include "learner/ppo_loss.h"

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
  // head and critic must outlive the updater. threads > 1 splits every
  // minibatch into that many contiguous row shards, one per thread, each
  // with its own replica of head and critic; the shards' gradients are
  // summed in shard order before the one optimizer step, so a given thread
  // count always gives the same bits (threads = 1 is the unsharded path).
  static absl::StatusOr<std::unique_ptr<PpoUpdater>> Create(ExecutionHorizonHead<float>* head,
                                                            DistributionalCritic<float>* critic,
                                                            const v1::PpoConfig& config,
                                                            int threads = 1);

  // `iteration` counts from 0; rng shuffles minibatches.
  UpdateStats Update(const ChunkBatch& batch, int iteration, Rng* rng);

  const v1::PpoConfig& config() const { return config_; }
  int threads() const { return threads_; }
  nn::AdamW<float>& head_optimizer() { return *head_opt_; }
  nn::AdamW<float>& critic_optimizer() { return *critic_opt_; }

 private:
  PpoUpdater(ExecutionHorizonHead<float>* head, DistributionalCritic<float>* critic,
             const v1::PpoConfig& config, int threads);

  // One shard's inputs and intermediates (threads > 1).
  struct Shard {
    nn::MatrixF input, logits, dlogits;
    nn::Mlp<float>::Cache cache;
    std::vector<int> h;
    std::vector<double> logp_old, adv, ret;
    double loss = 0.0;
  };
  // The critic's and the head's loss and summed gradient over `mb` rows of
  // the minibatch, computed by shards; the gradients land in the main
  // model's parameters. Returns the minibatch loss (the head's stats in *ps).
  double ShardedCriticGrad(const nn::MatrixF& cin, const std::vector<double>& ret, int mb);
  double ShardedHeadGrad(const nn::MatrixF& hin, const std::vector<int>& h,
                         const std::vector<double>& lp_old, const std::vector<double>& adv, int mb,
                         PpoLossStats* ps);
  // Copies the main model's stepped weights into the replicas.
  void SyncReplicas(bool head, bool critic);

  ExecutionHorizonHead<float>* head_;
  DistributionalCritic<float>* critic_;
  v1::PpoConfig config_;
  std::unique_ptr<nn::AdamW<float>> head_opt_;
  std::unique_ptr<nn::AdamW<float>> critic_opt_;
  int threads_ = 1;
  std::unique_ptr<ThreadPool> pool_;
  std::vector<std::unique_ptr<ExecutionHorizonHead<float>>> head_replicas_;    // shards 1..T-1
  std::vector<std::unique_ptr<DistributionalCritic<float>>> critic_replicas_;  // shards 1..T-1
  std::vector<Shard> shards_;
};

}  // namespace dehp

#endif  // DEHP_LEARNER_PPO_UPDATER_H_
