// Training-free horizon strategies (issue 14, item 2), each written from its
// paper's description, on the HorizonStrategy interface (horizon_strategy.h).
// Distances between chunks are taken in the base policy's normalised action
// units (StrategyInput::chunks_n). Each class says its source and what we
// simplified.
#ifndef DEHP_ACTOR_STRATEGIES_H_
#define DEHP_ACTOR_STRATEGIES_H_

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "actor/horizon_strategy.h"
#include "common/diffusion/chunk_sampler.h"
#include "common/diffusion/policy.h"

namespace dehp::actor {

// Temporal ensembling (ACT: Zhao et al., "Learning Fine-Grained Bimanual
// Manipulation with Low-Cost Hardware", 2023, section 3.3): the policy is
// queried at every step, and the executed action is the weighted average of
// every still-overlapping chunk's prediction for the current step, with
// weight exp(-m * i), i = 0 for the oldest prediction. One action per
// decision; H chunks overlap at most.
class TemporalEnsemble : public HorizonStrategy {
 public:
  TemporalEnsemble(int num_envs, int horizon, int action_dim, double m);
  std::string name() const override { return "temporal_ensemble"; }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override;
  // The normalised weights of n overlapping predictions, oldest first.
  static std::vector<double> Weights(int n, double m);

 private:
  struct Past {
    int t_start;
    std::vector<float> chunk;  // raw, H x A
  };
  int H_, A_;
  double m_;
  std::vector<std::deque<Past>> past_;  // per env
};

// Similarity-triggered replanning (after SGAC's adaptive chunking): a new
// chunk is sampled at every step, and the env switches to it only when its
// cosine similarity to the remaining current chunk (the overlapping steps,
// flattened) falls below tau; otherwise it keeps executing the current one.
// An exhausted chunk is always replaced.
class SimilaritySwitch : public HorizonStrategy {
 public:
  SimilaritySwitch(const diffusion::MinMaxNormalizer* action_norm, int horizon, int action_dim,
                   double tau)
      : norm_(action_norm), H_(horizon), A_(action_dim), tau_(tau) {}
  std::string name() const override { return "similarity"; }
  bool Replan(int, int, int) const override { return true; }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override;
  // Cosine similarity of two equal-length vectors (1 when both are zero).
  static double Cosine(const float* a, const float* b, int n);

 private:
  const diffusion::MinMaxNormalizer* norm_;
  int H_, A_;
  double tau_;
  nn::MatrixF q_, q_n_;
};

// Entropy-adaptive chunking (after AAC): N chunks are sampled per decision;
// the spread of the samples at each step (the standard deviation across
// samples, averaged over action dimensions) stands in for the policy's
// action entropy there, and the env executes the steps before the spread
// first exceeds tau (at least 1). Simplifications, ours: the spread replaces
// an entropy estimate, and the executed chunk is the sample nearest the
// samples' mean over those steps.
class EntropyCut : public HorizonStrategy {
 public:
  EntropyCut(int samples, int horizon, int action_dim, double tau)
      : N_(samples), H_(horizon), A_(action_dim), tau_(tau) {}
  std::string name() const override { return "entropy"; }
  int samples() const override { return N_; }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override;
  // For N chunks (N rows, H*A, normalised) starting at row `first`: h, and
  // the index of the executed sample.
  static int Cut(const nn::MatrixF& chunks_n, int first, int n, int horizon, int action_dim,
                 double tau, int* chosen);

 private:
  int N_, H_, A_;
  double tau_;
};

// Queue threshold (as in LeRobot's asynchronous inference client): a new
// chunk is requested once the queue holds at most round(fraction * H)
// actions; where it overlaps the remaining queue the two are blended
// 0.3 * old + 0.7 * new (LeRobot's default weighted average), and the rest of
// the new chunk follows. In a simulator that waits for the policy this is
// fixed h = H - threshold with blending at the seams.
class QueueThreshold : public HorizonStrategy {
 public:
  QueueThreshold(int horizon, int action_dim, double fraction);
  std::string name() const override { return "queue"; }
  bool Replan(int, int queued, int) const override { return queued <= threshold_; }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override;

 private:
  int H_, A_, threshold_;
};

// Seam blending under a chosen horizon (ours; issue 14's follow-up to the
// queue threshold, whose gain on multi_insertion is the blending): any
// HorizonPolicy (fixed h, a DEHP head, the speed cut) chooses h for each new
// chunk as it would alone, but the queue holds the whole chunk, and its first
// actions are blended with the previous chunk's predictions for the same steps
// (those left after its h executed): old_weight * old + (1 - old_weight) * new,
// as QueueThreshold blends its overlap. The env replans once h actions of it
// have run. The head sees the raw new chunk, as in training; the blend only
// changes what is executed. With FixedHorizon(h) and old_weight 0.3 this is
// QueueThreshold with threshold H - h, step for step.
class SeamBlend : public HorizonStrategy {
 public:
  // inner decides h; it is used as PolicyStrategy uses it.
  SeamBlend(std::unique_ptr<HorizonPolicy> inner, int num_envs, int horizon, int action_dim,
            double old_weight);
  std::string name() const override { return "seam_blend"; }
  bool Replan(int env, int queued, int) const override { return queued <= H_ - h_[env]; }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override;

 private:
  PolicyStrategy inner_;
  int H_, A_;
  float old_, new_;
  std::vector<int> h_;  // each env's h of its current chunk (H: no early replan)
  std::vector<std::vector<float>> inner_next_;
};

// Bidirectional decoding (BID: Liu et al., "Bidirectional Decoding: Improving
// Action Chunking via Closed-Loop Resampling", 2025): N chunks are sampled
// from the policy and N from a weaker one (an earlier checkpoint of the same
// pretraining run) at each decision, every h steps. Each strong sample a
// scores backward coherence, sum_j rho^j |a_j - p_(h+j)| against the previous
// chunk p's unexecuted predictions, plus forward contrast, the mean distance
// to the other strong samples minus the mean distance to the weak ones
// (distances sum_j rho^j |a_j - b_j| over the chunk); the lowest score is
// executed for h steps. Simplifications, ours: every strong sample is a
// positive (BID keeps the backward-coherent top set), and rho = 0.9.
class Bid : public HorizonStrategy {
 public:
  // weak is borrowed and must outlive this object.
  Bid(const diffusion::DiffusionPolicy* weak, ThreadPool* pool, uint64_t seed, int num_envs,
      int samples, int h, int horizon, int action_dim);
  std::string name() const override { return "bid"; }
  int samples() const override { return N_; }
  int calls_per_decision() const override { return 2 * N_; }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override;
  // The selection rule on normalised chunks: strong rows [first, first + n),
  // weak rows [weak_first, weak_first + n) of `weak`, prev (H*A) or null.
  static int Select(const nn::MatrixF& strong, int first, const nn::MatrixF& weak, int weak_first,
                    int n, const float* prev, int h, int horizon, int action_dim, double rho);

 private:
  const diffusion::DiffusionPolicy* weak_;
  diffusion::ShardedChunkSampler weak_sampler_;
  int N_, h_, H_, A_;
  std::vector<std::vector<Rng>> rngs_;      // [env][sample], the weak policy's noise
  std::vector<std::vector<float>> prev_n_;  // per env: the last executed chunk, normalised
  nn::MatrixF weak_obs_, weak_chunks_, weak_chunks_n_;
  std::vector<Rng> row_rngs_;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_STRATEGIES_H_
