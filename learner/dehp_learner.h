// The transport-independent DEHP learner: from one iteration's chunk
// transitions (any number of envs, each env's chunks in order) it computes
// critic values, step-discounted GAE per segment and runs the critic + PPO
// head update. Used by the single-process trainer and the gRPC learner.
#ifndef DEHP_LEARNER_DEHP_LEARNER_H_
#define DEHP_LEARNER_DEHP_LEARNER_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/chunk_shape.h"
#include "common/dehp/chunk_transition.h"
#include "common/dehp/distributional_critic.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/diffusion/normalizer.h"
#include "common/rng.h"
#include "dehp/v1/dehp.pb.h"
#include "learner/ppo_updater.h"

namespace dehp {

// The run's chunk shape (common/chunk_shape.h) and the learner's settings.
struct LearnerSpec : ChunkShape {
  v1::HeadConfig head;
  v1::CriticConfig critic;
  v1::PpoConfig ppo;
  uint64_t seed = 1;
  int threads = 1;  // data-parallel PPO minibatch shards (PpoUpdater::Create)
};

// The learner part of a run config for a task of the given shape.
LearnerSpec LearnerSpecFor(const ChunkShape& shape, const v1::TrainConfig& config);

class DehpLearner {
 public:
  // obs_norm (the base policy's) normalises observations for head and critic;
  // it is copied.
  static absl::StatusOr<std::unique_ptr<DehpLearner>> Create(
      const LearnerSpec& spec, const diffusion::MinMaxNormalizer& obs_norm);

  // Segments are split per env at episode ends; an env's last chunk in the
  // batch bootstraps from V(next_obs) unless its episode terminated.
  UpdateStats Learn(const std::vector<ChunkTransition>& transitions);

  const ExecutionHorizonHead<float>& head() const { return *head_; }
  const DistributionalCritic<float>& critic() const { return *critic_; }
  int64_t iteration() const { return iteration_; }
  const v1::PpoConfig& ppo() const { return updater_->config(); }

  // Normalised obs (B, obs_dim) of raw rows.
  void NormalizeObs(const nn::MatrixF& raw, nn::MatrixF* out) const {
    obs_norm_.Normalize(raw, out);
  }

  void Save(v1::LearnerCheckpoint* ckpt) const;
  // Fails (changing nothing) if shapes or configs disagree with this learner.
  absl::Status Restore(const v1::LearnerCheckpoint& ckpt, const std::string& what);

 private:
  DehpLearner(const LearnerSpec& spec, const diffusion::MinMaxNormalizer& obs_norm);

  LearnerSpec spec_;
  diffusion::MinMaxNormalizer obs_norm_;
  std::unique_ptr<ExecutionHorizonHead<float>> head_;
  std::unique_ptr<DistributionalCritic<float>> critic_;
  std::unique_ptr<PpoUpdater> updater_;
  Rng rng_;
  int64_t iteration_ = 0;
};

}  // namespace dehp

#endif  // DEHP_LEARNER_DEHP_LEARNER_H_
