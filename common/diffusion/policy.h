// The frozen base policy: the epsilon network, its noise schedule, the
// observation/action normalisers and the sampler settings, as one unit.
#ifndef DEHP_COMMON_DIFFUSION_POLICY_H_
#define DEHP_COMMON_DIFFUSION_POLICY_H_

#include <memory>

#include "absl/status/statusor.h"
#include "common/diffusion/diffusion_mlp.h"
#include "common/diffusion/noise_schedule.h"
#include "common/diffusion/normalizer.h"
#include "dehp/v1/policy.pb.h"

namespace dehp::diffusion {

// Fills defaults (K = 5, clips 1 and 3) and checks ranges against T and the
// action width (binary_actions).
absl::StatusOr<v1::SamplerConfig> ResolveSamplerConfig(const v1::SamplerConfig& config,
                                                       int denoising_steps, int action_dim);

class DiffusionPolicy {
 public:
  // Validates everything once: configs, normaliser widths against obs_dim and
  // action_dim. The model's weights start at zero; load or train them.
  static absl::StatusOr<std::unique_ptr<DiffusionPolicy>> Create(
      const v1::DiffusionMlpConfig& model, const v1::SamplerConfig& sampler,
      const v1::NormStats& norm);

  DiffusionMlp<float>& model() { return *model_; }
  const DiffusionMlp<float>& model() const { return *model_; }
  const NoiseSchedule& schedule() const { return schedule_; }
  const MinMaxNormalizer& obs_normalizer() const { return obs_norm_; }
  const MinMaxNormalizer& action_normalizer() const { return action_norm_; }
  const v1::SamplerConfig& sampler_config() const { return sampler_; }
  // Replaces the sampler settings (e.g. more DDIM steps for an evaluation);
  // validated like Create's. The weights are untouched.
  absl::Status SetSamplerConfig(const v1::SamplerConfig& sampler);
  v1::NormStats norm_stats() const;

  const ChunkShape& shape() const { return model_->shape(); }
  int obs_dim() const { return shape().obs_dim; }
  int action_dim() const { return shape().action_dim; }
  int horizon() const { return shape().horizon; }

 private:
  DiffusionPolicy(std::unique_ptr<DiffusionMlp<float>> model, const v1::SamplerConfig& sampler,
                  MinMaxNormalizer obs_norm, MinMaxNormalizer action_norm);

  std::unique_ptr<DiffusionMlp<float>> model_;
  NoiseSchedule schedule_;
  v1::SamplerConfig sampler_;
  MinMaxNormalizer obs_norm_;
  MinMaxNormalizer action_norm_;
};

}  // namespace dehp::diffusion

#endif  // DEHP_COMMON_DIFFUSION_POLICY_H_
