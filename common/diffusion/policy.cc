#include "common/diffusion/policy.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace dehp::diffusion {

absl::StatusOr<v1::SamplerConfig> ResolveSamplerConfig(const v1::SamplerConfig& in,
                                                       int denoising_steps, int action_dim) {
  v1::SamplerConfig c = in;
  for (const v1::BinaryAction& b : c.binary_actions()) {
    if (b.dim() < 0 || b.dim() >= action_dim || !(std::abs(b.threshold()) < 1.0f)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "sampler config: binary_actions needs dim in [0, ", action_dim,
          ") and threshold in (-1, 1), got dim ", b.dim(), " threshold ", b.threshold()));
    }
  }
  if (c.ddim_steps() == 0) c.set_ddim_steps(5);
  if (c.denoised_clip() == 0.0f) c.set_denoised_clip(1.0f);
  if (c.randn_clip() == 0.0f) c.set_randn_clip(3.0f);
  if (c.ddim_steps() < 1 || c.ddim_steps() > denoising_steps) {
    return absl::InvalidArgumentError(absl::StrCat("sampler config: ddim_steps must be in [1, ",
                                                   denoising_steps, "], got ", c.ddim_steps()));
  }
  if (!(c.eta() >= 0.0 && c.eta() <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sampler config: eta must be in [0, 1], got ", c.eta()));
  }
  if (!(c.denoised_clip() > 0.0f) || !(c.randn_clip() > 0.0f) || !std::isfinite(c.randn_clip()) ||
      !std::isfinite(c.denoised_clip())) {
    return absl::InvalidArgumentError("sampler config: clips must be positive and finite");
  }
  return c;
}

absl::StatusOr<std::unique_ptr<DiffusionPolicy>> DiffusionPolicy::Create(
    const v1::DiffusionMlpConfig& model_config, const v1::SamplerConfig& sampler_config,
    const v1::NormStats& norm) {
  absl::StatusOr<std::unique_ptr<DiffusionMlp<float>>> model =
      DiffusionMlp<float>::Create(model_config);
  if (!model.ok()) return model.status();
  const v1::DiffusionMlpConfig& mc = (*model)->config();
  absl::StatusOr<v1::SamplerConfig> sampler =
      ResolveSamplerConfig(sampler_config, mc.denoising_steps(), (*model)->shape().action_dim);
  if (!sampler.ok()) return sampler.status();
  absl::StatusOr<MinMaxNormalizer> obs_norm =
      MinMaxNormalizer::Create({norm.obs_min().begin(), norm.obs_min().end()},
                               {norm.obs_max().begin(), norm.obs_max().end()});
  if (!obs_norm.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("observation ", obs_norm.status().message()));
  }
  absl::StatusOr<MinMaxNormalizer> action_norm =
      MinMaxNormalizer::Create({norm.action_min().begin(), norm.action_min().end()},
                               {norm.action_max().begin(), norm.action_max().end()});
  if (!action_norm.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("action ", action_norm.status().message()));
  }
  const ChunkShape& shape = (*model)->shape();
  if (obs_norm->dim() != shape.obs_dim || action_norm->dim() != shape.action_dim) {
    return absl::InvalidArgumentError(absl::StrCat(
        "normaliser stats have ", obs_norm->dim(), " observation and ", action_norm->dim(),
        " action columns; the model expects ", shape.obs_dim, " and ", shape.action_dim));
  }
  return std::unique_ptr<DiffusionPolicy>(new DiffusionPolicy(
      std::move(*model), *sampler, std::move(*obs_norm), std::move(*action_norm)));
}

DiffusionPolicy::DiffusionPolicy(std::unique_ptr<DiffusionMlp<float>> model,
                                 const v1::SamplerConfig& sampler, MinMaxNormalizer obs_norm,
                                 MinMaxNormalizer action_norm)
    : model_(std::move(model)),
      schedule_(NoiseSchedule::Cosine(model_->config().denoising_steps())),
      sampler_(sampler),
      obs_norm_(std::move(obs_norm)),
      action_norm_(std::move(action_norm)) {}

v1::NormStats DiffusionPolicy::norm_stats() const {
  v1::NormStats n;
  for (float v : obs_norm_.min()) n.add_obs_min(v);
  for (float v : obs_norm_.max()) n.add_obs_max(v);
  for (float v : action_norm_.min()) n.add_action_min(v);
  for (float v : action_norm_.max()) n.add_action_max(v);
  return n;
}

absl::Status DiffusionPolicy::SetSamplerConfig(const v1::SamplerConfig& sampler) {
  absl::StatusOr<v1::SamplerConfig> resolved =
      ResolveSamplerConfig(sampler, model_->config().denoising_steps(), shape().action_dim);
  if (!resolved.ok()) return resolved.status();
  sampler_ = *resolved;
  return absl::OkStatus();
}

}  // namespace dehp::diffusion
