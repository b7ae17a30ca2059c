#include "common/diffusion/chunk_sampler.h"

#include <algorithm>
#include <cmath>

#include "common/nn/gemm.h"
#include "common/nn/mish.h"

namespace dehp::diffusion {

NoiseSource RowStreamNoise(absl::Span<Rng> rngs) {
  return [rngs](int /*step*/, nn::MatrixF* noise) {
    for (Eigen::Index b = 0; b < noise->rows(); ++b) {
      Rng& rng = rngs[b];
      for (Eigen::Index j = 0; j < noise->cols(); ++j) {
        (*noise)(b, j) = static_cast<float>(rng.Normal());
      }
    }
  };
}

ChunkSampler::ChunkSampler(const DiffusionPolicy* policy)
    : policy_(policy),
      first_cond_cols_(
          nn::ColBlock(policy->model().mlp().first().weight().value,
                       policy->model().chunk_dim() + policy->model().config().time_dim(),
                       policy->model().cond_dim())),
      first_chunk_cols_(nn::ColBlock(policy->model().mlp().first().weight().value, 0,
                                     policy->model().chunk_dim())),
      rest_(policy->model().mlp()),
      time_rows_(policy->schedule().num_steps),
      have_time_row_(policy->schedule().num_steps, false) {
  for (const nn::Linear<float>* l : policy->model().cond_layers()) {
    cond_layers_.push_back({nn::PackedMatrix(nn::View(l->weight().value)), l->bias().value.row(0)});
  }
}

const nn::MatrixF& ChunkSampler::TimeRow(int t) {
  if (!have_time_row_[t]) {
    // (1, d) embedding of step t times the time columns of layer 0.
    const DiffusionMlp<float>& m = policy_->model();
    nn::TimeEmbedding<float>::Cache cache;
    nn::MatrixF emb;
    m.time_embedding().Forward({static_cast<double>(t)}, &emb, &cache);
    const nn::MatrixF& w0 = m.mlp().first().weight().value;
    nn::Gemm<float>(nn::View(emb), false, nn::ColBlock(w0, m.chunk_dim(), m.config().time_dim()),
                    true, 1.0f, 0.0f, &time_rows_[t]);
    have_time_row_[t] = true;
  }
  return time_rows_[t];
}

void ChunkSampler::Begin(const nn::MatrixF& obs) {
  const DiffusionMlp<float>& m = policy_->model();
  policy_->obs_normalizer().Normalize(obs, &obs_norm_);
  // cond (B, c): Linear -> Mish -> ... -> Linear, or the observation itself.
  cond_ = obs_norm_;
  for (size_t i = 0; i < cond_layers_.size(); ++i) {
    cond_tmp_.resize(cond_.rows(), cond_layers_[i].w.rows());
    cond_tmp_.rowwise() = cond_layers_[i].b;
    cond_layers_[i].w.MultiplyTransposed(nn::View(cond_), true, &cond_tmp_);
    if (i + 1 < cond_layers_.size())
      nn::MishForward(cond_tmp_, &cond_);
    else
      std::swap(cond_, cond_tmp_);
  }
  // static0 (B, w) = cond W0[:, cond cols]^T + b0, shared by all K steps.
  static0_.resize(obs.rows(), m.mlp().first().out());
  static0_.rowwise() = m.mlp().first().bias().value.row(0);
  first_cond_cols_.MultiplyTransposed(nn::View(cond_), true, &static0_);
}

void ChunkSampler::PredictNoise(const nn::MatrixF& x, int t, nn::MatrixF* eps) {
  hidden0_ = static0_;
  hidden0_.rowwise() += TimeRow(t).row(0);
  first_chunk_cols_.MultiplyTransposed(nn::View(x), true, &hidden0_);
  rest_.ForwardFromHidden(hidden0_, eps);
}

void ChunkSampler::Finish(nn::MatrixF* chunks) {
  x_ = x_.cwiseMax(-1.0f).cwiseMin(1.0f);
  const v1::SamplerConfig& sc = policy_->sampler_config();
  if (sc.binary_actions_size() > 0) {
    const int A = policy_->action_dim();
    const Eigen::Index steps = x_.cols() / A;
    for (const v1::BinaryAction& b : sc.binary_actions()) {
      for (Eigen::Index r = 0; r < x_.rows(); ++r) {
        for (Eigen::Index k = 0; k < steps; ++k) {
          float& v = x_(r, k * A + b.dim());
          v = v > b.threshold() ? 1.0f : -1.0f;
        }
      }
    }
  }
  policy_->action_normalizer().UnnormalizeChunks(x_, chunks);
}

void ChunkSampler::SampleDdim(const nn::MatrixF& obs, const NoiseSource& noise, nn::MatrixF* chunks,
                              double eta) {
  const v1::SamplerConfig& sc = policy_->sampler_config();
  if (eta < 0.0) eta = sc.eta();
  const float dclip = sc.denoised_clip();
  const float rclip = sc.randn_clip();
  const NoiseSchedule& s = policy_->schedule();
  const std::vector<int> steps = s.DdimTimesteps(sc.ddim_steps());
  const Eigen::Index batch = obs.rows();
  const int chunk = policy_->model().chunk_dim();

  Begin(obs);
  x_.resize(batch, chunk);
  noise(0, &x_);
  x_ = x_.cwiseMax(-rclip).cwiseMin(rclip);
  for (size_t i = 0; i < steps.size(); ++i) {
    const int t = steps[i];
    const double a = s.alphas_cumprod[t];
    const double a_prev = i + 1 < steps.size() ? s.alphas_cumprod[steps[i + 1]] : 1.0;
    PredictNoise(x_, t, &eps_);
    // x0 = (x - sqrt(1 - a) eps) / sqrt(a), clipped; eps re-derived from it.
    const float sa = static_cast<float>(std::sqrt(a));
    const float s1a = static_cast<float>(std::sqrt(1.0 - a));
    x0_.array() = ((x_.array() - s1a * eps_.array()) / sa).max(-dclip).min(dclip);
    eps_.array() = (x_.array() - sa * x0_.array()) / s1a;
    const double sigma = eta * std::sqrt((1.0 - a_prev) / (1.0 - a) * (1.0 - a / a_prev));
    const float c_x0 = static_cast<float>(std::sqrt(a_prev));
    const float c_eps = static_cast<float>(std::sqrt(std::max(0.0, 1.0 - a_prev - sigma * sigma)));
    x_.array() = c_x0 * x0_.array() + c_eps * eps_.array();
    if (sigma > 0.0) {
      z_.resize(batch, chunk);
      noise(static_cast<int>(i) + 1, &z_);
      x_.array() += static_cast<float>(sigma) * z_.array().max(-rclip).min(rclip);
    }
  }
  Finish(chunks);
}

void ChunkSampler::SampleDdpm(const nn::MatrixF& obs, const NoiseSource& noise,
                              nn::MatrixF* chunks) {
  const v1::SamplerConfig& sc = policy_->sampler_config();
  const float dclip = sc.denoised_clip();
  const float rclip = sc.randn_clip();
  const NoiseSchedule& s = policy_->schedule();
  const Eigen::Index batch = obs.rows();
  const int chunk = policy_->model().chunk_dim();

  Begin(obs);
  x_.resize(batch, chunk);
  noise(0, &x_);
  x_ = x_.cwiseMax(-rclip).cwiseMin(rclip);
  for (int j = 1; j <= s.num_steps; ++j) {
    const int t = s.num_steps - j;
    const double ab = s.alphas_cumprod[t];
    const double ab_prev = s.alphas_cumprod_prev[t];
    const double beta = s.betas[t];
    PredictNoise(x_, t, &eps_);
    const float r1 = static_cast<float>(std::sqrt(1.0 / ab));
    const float r2 = static_cast<float>(std::sqrt(1.0 / ab - 1.0));
    x0_.array() = (r1 * x_.array() - r2 * eps_.array()).max(-dclip).min(dclip);
    // posterior mean and (clipped-log) variance of q(x_{t-1} | x_t, x0)
    const float c1 = static_cast<float>(beta * std::sqrt(ab_prev) / (1.0 - ab));
    const float c2 = static_cast<float>((1.0 - ab_prev) * std::sqrt(s.alphas[t]) / (1.0 - ab));
    const double var = beta * (1.0 - ab_prev) / (1.0 - ab);
    double std_dev = std::exp(0.5 * std::log(std::max(var, 1e-20)));
    std_dev = t > 0 ? std::max(std_dev, 1e-3) : 0.0;
    x_.array() = c1 * x0_.array() + c2 * x_.array();
    if (std_dev > 0.0) {
      z_.resize(batch, chunk);
      noise(j, &z_);
      x_.array() += static_cast<float>(std_dev) * z_.array().max(-rclip).min(rclip);
    }
  }
  Finish(chunks);
}

void ChunkSampler::SampleDdim(const nn::MatrixF& obs, absl::Span<Rng> rngs, nn::MatrixF* chunks) {
  SampleDdim(obs, RowStreamNoise(rngs), chunks);
}

ShardedChunkSampler::ShardedChunkSampler(const DiffusionPolicy* policy, ThreadPool* pool,
                                         int shard_rows)
    : pool_(pool), shard_rows_(std::max(1, shard_rows)) {
  for (int w = 0; w < pool_->num_threads(); ++w) {
    samplers_.push_back(std::make_unique<ChunkSampler>(policy));
  }
}

void ShardedChunkSampler::SampleDdim(const nn::MatrixF& obs, absl::Span<Rng> rngs,
                                     nn::MatrixF* chunks) {
  const Eigen::Index batch = obs.rows();
  const int num_shards = static_cast<int>((batch + shard_rows_ - 1) / shard_rows_);
  chunks->resize(batch, samplers_[0]->chunk_dim());
  pool_->ParallelFor(num_shards, [&](int shard, int worker) {
    const Eigen::Index r0 = static_cast<Eigen::Index>(shard) * shard_rows_;
    const Eigen::Index n = std::min<Eigen::Index>(shard_rows_, batch - r0);
    const nn::MatrixF shard_obs = obs.middleRows(r0, n);
    nn::MatrixF shard_chunks;
    samplers_[worker]->SampleDdim(shard_obs, rngs.subspan(r0, n), &shard_chunks);
    chunks->middleRows(r0, n) = shard_chunks;
  });
}

}  // namespace dehp::diffusion
