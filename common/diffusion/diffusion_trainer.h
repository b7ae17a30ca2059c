// Epsilon-prediction training of the base policy:
//   t ~ U{0..T-1}, eps ~ N(0, I), x_t = sqrt(abar_t) x0 + sqrt(1 - abar_t) eps,
//   loss = mean over B*H*A of (eps_theta(x_t, t, obs) - eps)^2,
// AdamW with a warmup + cosine schedule, and an EMA of the parameters that
// becomes the policy's sampling weights.
#ifndef DEHP_COMMON_DIFFUSION_DIFFUSION_TRAINER_H_
#define DEHP_COMMON_DIFFUSION_DIFFUSION_TRAINER_H_

#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/diffusion/diffusion_mlp.h"
#include "common/diffusion/policy.h"
#include "common/nn/adamw.h"
#include "common/nn/ema.h"
#include "common/nn/lr_schedule.h"
#include "common/rng.h"
#include "dehp/v1/checkpoint.pb.h"
#include "dehp/v1/policy.pb.h"

namespace dehp::diffusion {

// Fills defaults (batch 256, lr 1e-4, wd 1e-6, EMA 0.995) and checks ranges.
absl::StatusOr<v1::PretrainConfig> ResolvePretrainConfig(const v1::PretrainConfig& config);

// Loss of one batch and its gradients, accumulated into model's parameters.
// obs is (B, obs_dim) normalised, x0 and eps are (B, H*A), t holds B steps.
double EpsilonMseLossAndGrad(DiffusionMlp<float>* model, const NoiseSchedule& schedule,
                             const nn::MatrixF& obs, const nn::MatrixF& x0,
                             const std::vector<int>& t, const nn::MatrixF& eps,
                             typename DiffusionMlp<float>::Cache* cache);

class DiffusionTrainer {
 public:
  // Trains a copy of policy's weights; the EMA is written back into policy by
  // PublishEma(). policy must outlive the trainer.
  static absl::StatusOr<std::unique_ptr<DiffusionTrainer>> Create(DiffusionPolicy* policy,
                                                                  const v1::PretrainConfig& config);

  // One optimisation step on a batch; draws t and eps from rng. Returns the
  // loss before the update.
  double Step(const nn::MatrixF& obs, const nn::MatrixF& x0, Rng* rng);

  // Copies the EMA parameters into the policy's model (the sampling weights).
  void PublishEma();

  int64_t step() const { return optimizer_->step_count(); }
  double learning_rate() const { return schedule_.At(step()); }
  const v1::PretrainConfig& config() const { return config_; }
  DiffusionMlp<float>& model() { return *model_; }

  // Resume state: raw parameters, Adam moments and step.
  void SaveState(v1::TrainingState* state) const;
  absl::Status RestoreState(const v1::TrainingState& state, const std::string& what);

 private:
  DiffusionTrainer(DiffusionPolicy* policy, std::unique_ptr<DiffusionMlp<float>> model,
                   const v1::PretrainConfig& config);

  DiffusionPolicy* policy_;
  std::unique_ptr<DiffusionMlp<float>> model_;
  v1::PretrainConfig config_;
  nn::CosineSchedule schedule_;
  std::unique_ptr<nn::AdamW<float>> optimizer_;
  std::unique_ptr<nn::Ema<float>> ema_;
  typename DiffusionMlp<float>::Cache cache_;
  nn::MatrixF eps_;
  std::vector<int> t_;
};

}  // namespace dehp::diffusion

#endif  // DEHP_COMMON_DIFFUSION_DIFFUSION_TRAINER_H_
