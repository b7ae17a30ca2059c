// Horizon strategies at evaluation (issue 14): one interface for every way of
// deciding when to replan on a frozen chunk policy — fixed h, the DEHP head,
// and the training-free baselines of actor/strategies.h — and the rollout
// loop that runs them over a batch of envs.
//
// At every step, each active env whose queue is empty, or whose strategy asks
// to replan early (Replan), takes part in one batched decision: the rollout
// draws samples() chunks per deciding env in one batched base-policy call,
// and the strategy writes each env's new action queue (1..H actions; it may
// keep the old queue, blend chunks or average them). Then every env steps once.
//
// Determinism: sample k of env i draws from its own stream (k = 0 is the
// stream Rollout uses, so a HorizonPolicy run through PolicyStrategy gives
// Rollout's episodes exactly); strategies keep per-env state only. Results
// are identical for any thread count.
//
// Thread-safety: a StrategyRollout and its strategy are used from one thread
// (the batched sampler and the envs use the pool internally).
#ifndef DEHP_ACTOR_HORIZON_STRATEGY_H_
#define DEHP_ACTOR_HORIZON_STRATEGY_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "actor/batched_envs.h"
#include "actor/rollout.h"
#include "common/diffusion/chunk_sampler.h"
#include "common/diffusion/policy.h"
#include "common/nn/tensor.h"
#include "common/rng.h"
#include "common/thread_pool.h"

namespace dehp::actor {

// One batched decision: B deciding envs, K = samples() chunks each.
struct StrategyInput {
  std::vector<int> envs;  // ascending
  std::vector<int> t;     // each env's step in its episode (0: a new episode began)
  nn::MatrixF obs;        // (B, obs_dim), raw
  nn::MatrixF chunks;     // (B * K, H * A), raw; env b's samples are rows b*K .. b*K + K - 1
  // The same, normalised by the base policy's normalisers (the units of the
  // head's input, in which distances between chunks are taken).
  nn::MatrixF obs_n, chunks_n;
  // Each env's actions still queued (rows x A, raw), oldest first.
  std::vector<std::vector<float>> queued;
  std::vector<Rng*> rngs;  // each env's stream (for strategies that sample)
  // Each env's stages completed so far in its current episode (the env's
  // info, not its observation): privileged, for diagnostic oracles only.
  std::vector<int> stages_done;
};

class HorizonStrategy {
 public:
  virtual ~HorizonStrategy() = default;
  virtual std::string name() const = 0;
  // Chunks drawn from the base policy per decision.
  virtual int samples() const { return 1; }
  // Denoiser calls per decision and env, for the compute accounting: samples()
  // plus any the strategy makes itself (BID's weaker policy).
  virtual int calls_per_decision() const { return samples(); }
  // Whether env i decides now although `queued` > 0 actions remain;
  // stages_done is its episode's stage progress (privileged, as in
  // StrategyInput).
  virtual bool Replan(int /*env*/, int /*queued*/, int /*stages_done*/) const { return false; }
  // Writes next[b], env b's new queue: 1..H rows x A (raw), which replaces
  // whatever it had queued. chosen_h[b] reports how many actions of the
  // newest chunk the decision committed to (for the mean executed h).
  virtual void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
                      std::vector<int>* chosen_h) = 0;
};

// A HorizonPolicy (fixed h, DEHP head, speed cut, oracle) as a strategy:
// one sample, no early replanning, the first h actions of the chunk.
class PolicyStrategy : public HorizonStrategy {
 public:
  PolicyStrategy(std::string name, std::unique_ptr<HorizonPolicy> policy, int horizon,
                 int action_dim)
      : name_(std::move(name)), policy_(std::move(policy)), H_(horizon), A_(action_dim) {}
  std::string name() const override { return name_; }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override;

 private:
  std::string name_;
  std::unique_ptr<HorizonPolicy> policy_;
  int H_, A_;
  std::vector<int> h_;
  std::vector<double> logp_;
};

class StrategyRollout {
 public:
  // All pointers are borrowed; seed is the rollout's (as for Rollout).
  StrategyRollout(BatchedEnvs* envs, const diffusion::DiffusionPolicy* policy, ThreadPool* pool,
                  uint64_t seed, HorizonStrategy* strategy);

  void Reset();
  // One batched decision (for the envs that need one) and one env step;
  // finished episodes are appended (decisions = denoiser calls).
  void Step(std::vector<EpisodeSummary>* episodes);
  // Decisions made, and those that adopted new actions (chosen_h > 0), over
  // all episodes.
  int64_t decisions() const { return decisions_total_; }
  int64_t adopted() const { return adopted_total_; }

 private:
  BatchedEnvs* envs_;
  const diffusion::DiffusionPolicy* policy_;
  diffusion::ShardedChunkSampler sampler_;
  HorizonStrategy* strategy_;
  std::vector<std::vector<Rng>> rngs_;  // [env][sample]
  std::vector<int> calls_;              // denoiser calls in each env's episode
  int64_t decisions_total_ = 0, adopted_total_ = 0;
  StrategyInput in_;
  std::vector<std::vector<float>> next_;
  std::vector<int> chosen_h_;
  std::vector<Rng> row_rngs_;
  std::vector<int> t_before_;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_HORIZON_STRATEGY_H_
