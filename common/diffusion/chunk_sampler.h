// Draws action chunks from a frozen DiffusionPolicy by DDIM (K steps, eta)
// or DDPM ancestral sampling.
//
// Pipeline per call: normalise obs -> encode cond once -> K denoising steps
// (first layer split into a per-chunk part, a per-step time part computed
// once per sampler, and the noisy-chunk product) -> clip -> unnormalise.
// The split computes the same function as the concatenated input.
//
// Not thread-safe: one sampler per thread. It reads the policy's weights;
// build a new sampler if they change.
#ifndef DEHP_COMMON_DIFFUSION_CHUNK_SAMPLER_H_
#define DEHP_COMMON_DIFFUSION_CHUNK_SAMPLER_H_

#include <functional>
#include <memory>
#include <vector>

#include "absl/types/span.h"
#include "common/diffusion/policy.h"
#include "common/nn/packed_matrix.h"
#include "common/nn/residual_mlp.h"
#include "common/rng.h"
#include "common/thread_pool.h"

namespace dehp::diffusion {

// Fills noise (B, H*A) with standard normal draws for denoising step `step`
// (0 = the initial x_T, i = the i-th update). Values are clipped by the
// sampler, not by the source.
using NoiseSource = std::function<void(int step, nn::MatrixF* noise)>;

// Row b of every draw comes from rngs[b]: a row's chunk depends only on its
// own stream, never on its batch neighbours or the thread count.
NoiseSource RowStreamNoise(absl::Span<Rng> rngs);

class ChunkSampler {
 public:
  explicit ChunkSampler(const DiffusionPolicy* policy);

  // obs is (B, obs_dim) raw; chunks is (B, H*A) raw actions, row-major over
  // (H, A). eta < 0 means the policy's configured eta.
  void SampleDdim(const nn::MatrixF& obs, const NoiseSource& noise, nn::MatrixF* chunks,
                  double eta = -1.0);
  void SampleDdpm(const nn::MatrixF& obs, const NoiseSource& noise, nn::MatrixF* chunks);

  // Convenience: DDIM with per-row streams; rngs.size() == obs.rows().
  void SampleDdim(const nn::MatrixF& obs, absl::Span<Rng> rngs, nn::MatrixF* chunks);

  int chunk_dim() const { return policy_->model().chunk_dim(); }

 private:
  // Caches the normalised observation's contribution to the first layer.
  void Begin(const nn::MatrixF& obs);
  // eps (B, H*A) for noisy chunks x at diffusion step t.
  void PredictNoise(const nn::MatrixF& x, int t, nn::MatrixF* eps);
  const nn::MatrixF& TimeRow(int t);
  void Finish(nn::MatrixF* chunks);

  struct PackedAffine {
    nn::PackedMatrix w;
    Eigen::RowVectorXf b;
  };

  const DiffusionPolicy* policy_;
  // Every product goes through packed weights, so a row's result never
  // depends on its batch neighbours (the kernel is row-independent).
  std::vector<PackedAffine> cond_layers_;  // cond encoder, Mish between layers
  nn::PackedMatrix first_cond_cols_;       // layer 0 columns that read cond, (w, c)
  nn::PackedMatrix first_chunk_cols_;      // layer 0 columns that read x_t, (w, H*A)
  nn::FrozenResidualMlp rest_;             // everything after layer 0
  std::vector<nn::MatrixF> time_rows_;     // per t: (1, w) time part of layer 0, lazily
  std::vector<bool> have_time_row_;
  nn::MatrixF obs_norm_, cond_, cond_tmp_, static0_, hidden0_, x_, eps_, x0_, z_;
};

// Samples a large batch on a thread pool in fixed shards of shard_rows rows,
// one ChunkSampler per worker. Shard boundaries depend only on shard_rows,
// so the chunks are bit-identical for any thread count.
class ShardedChunkSampler {
 public:
  ShardedChunkSampler(const DiffusionPolicy* policy, ThreadPool* pool, int shard_rows = 32);

  // obs (B, obs_dim) raw, rngs.size() == B, chunks (B, H*A) raw.
  void SampleDdim(const nn::MatrixF& obs, absl::Span<Rng> rngs, nn::MatrixF* chunks);

 private:
  ThreadPool* pool_;
  int shard_rows_;
  std::vector<std::unique_ptr<ChunkSampler>> samplers_;  // one per worker
};

}  // namespace dehp::diffusion

#endif  // DEHP_COMMON_DIFFUSION_CHUNK_SAMPLER_H_
