// The DEHP rollout loop over a batch of envs (DESIGN.md, Actor): every step,
// envs with an empty action queue get a chunk from one batched base-policy
// call, a horizon h from one batched horizon-policy call, and the first h
// actions are queued; then all envs step once. A chunk transition is
// complete when its h actions have run or the episode ended.
//
// Thread-safety: a Rollout, its BatchedEnvs and its HorizonPolicy are used
// from one thread at a time (the sampler and the envs use the pool
// internally). Results do not depend on the pool's size.
#ifndef DEHP_ACTOR_ROLLOUT_H_
#define DEHP_ACTOR_ROLLOUT_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "actor/batched_envs.h"
#include "common/dehp/chunk_transition.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/diffusion/chunk_sampler.h"
#include "common/diffusion/policy.h"
#include "common/nn/tensor.h"
#include "common/rng.h"
#include "common/thread_pool.h"

namespace dehp::actor {

using ::dehp::ChunkTransition;

// Chooses h in 1..H for a batch of decisions. obs_n (B, obs_dim) and chunk_n
// (B, H*A) are normalised; rngs[b] is decision b's env stream.
class HorizonPolicy {
 public:
  virtual ~HorizonPolicy() = default;
  virtual void Choose(const nn::MatrixF& obs_n, const nn::MatrixF& chunk_n,
                      const std::vector<Rng*>& rngs, std::vector<int>* h,
                      std::vector<double>* logp) = 0;
  // Recorded in each transition as the version that chose its h.
  virtual int64_t version() const { return 0; }
};

// Always the same h (the fixed-horizon baseline); logp = 0.
class FixedHorizon : public HorizonPolicy {
 public:
  explicit FixedHorizon(int h) : h_(h) {}
  void Choose(const nn::MatrixF& obs_n, const nn::MatrixF&, const std::vector<Rng*>&,
              std::vector<int>* h, std::vector<double>* logp) override;

 private:
  int h_;
};

// pi_len from a head: sampled (training) or its mode (greedy evaluation).
class HeadHorizon : public HorizonPolicy {
 public:
  HeadHorizon(const ExecutionHorizonHead<float>* head, bool greedy)
      : head_(head), greedy_(greedy) {}
  void Choose(const nn::MatrixF& obs_n, const nn::MatrixF& chunk_n, const std::vector<Rng*>& rngs,
              std::vector<int>* h, std::vector<double>* logp) override;
  int64_t version() const override { return version_; }
  // The head's weights generation (set when an actor loads new weights).
  void set_version(int64_t v) { version_ = v; }

 private:
  const ExecutionHorizonHead<float>* head_;
  bool greedy_;
  int64_t version_ = 0;
  nn::MatrixF input_, logits_, logp_all_;
};

struct EpisodeSummary {
  int env = 0;
  int64_t episode = 0;
  bool success = false;
  int length = 0;
  int stages_done = 0;
  int decisions = 0;  // base-policy calls
  bool warning = false;
};

class Rollout {
 public:
  // All pointers are borrowed. gamma discounts R_k inside a chunk.
  Rollout(BatchedEnvs* envs, const diffusion::DiffusionPolicy* policy, ThreadPool* pool,
          uint64_t seed, double gamma);

  // Starts every env's first episode.
  void Reset();
  // Runs one batched decision (for envs that need one) and one env step.
  // Completed transitions and episodes are appended to the outputs.
  void Step(HorizonPolicy* horizon, std::vector<ChunkTransition>* transitions,
            std::vector<EpisodeSummary>* episodes);
  // True while env i is in the middle of a chunk.
  bool in_chunk(int i) const { return open_[i].h > 0; }

  BatchedEnvs& envs() { return *envs_; }

 private:
  void Close(int i, const float* next_obs, std::vector<ChunkTransition>* out);

  BatchedEnvs* envs_;
  const diffusion::DiffusionPolicy* policy_;
  diffusion::ShardedChunkSampler sampler_;
  double gamma_;
  std::vector<Rng> policy_rngs_;  // base-policy noise, one stream per env
  std::vector<ChunkTransition> open_;
  std::vector<int> steps_in_chunk_;
  std::vector<int> chunk_counter_, decisions_;
  nn::MatrixF obs_, obs_n_, chunks_, chunks_n_;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_ROLLOUT_H_
