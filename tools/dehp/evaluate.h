// Fixed-budget evaluation of a frozen base policy with a horizon policy
// (fixed h or a trained head) over N episodes x S seeds.
#ifndef DEHP_TOOLS_DEHP_EVALUATE_H_
#define DEHP_TOOLS_DEHP_EVALUATE_H_

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "actor/horizon_strategy.h"
#include "actor/rollout.h"
#include "actor/task.h"
#include "common/diffusion/policy.h"
#include "common/thread_pool.h"

namespace dehp::cli {

struct EvalOptions {
  int episodes = 100;  // per seed
  int seeds = 3;
  uint64_t seed = 1;  // seed s uses DomainSeed(seed + s, kEval)
  int envs = 32;
  int threads = 2;
  double gamma = 0.99;
};

struct SeedResult {
  double success = 0.0;
  std::vector<double> stage_success;  // fraction with >= k stages done
  double mean_length = 0.0;
  double mean_executed_h = 0.0;
  double calls_per_episode = 0.0;
  double warning_rate = 0.0;
};

struct EvalResult {
  std::vector<SeedResult> seeds;
  int episodes_per_seed = 0;
  double action_noise = 0.0;
  // Mean and std over seeds.
  double success_mean = 0, success_std = 0;
  std::vector<double> stage_mean, stage_std;
  double length_mean = 0, executed_h_mean = 0, calls_mean = 0;
  // Wall time of the evaluation per episode, on `threads` threads (ms).
  double ms_per_episode = 0;
  int threads = 1;
  // Per-decision (distance feature, h) pairs when a feature is given.
  std::vector<std::pair<double, int>> decisions;
  std::string Json() const;
};

// A feature of a decision's raw observation, e.g. distance to the goal.
using DecisionFeature = std::function<double(const std::vector<float>& obs)>;

// Sees every chunk decision of the evaluation: the seed's index (0..seeds-1)
// and the transition (env, episode, t_start, obs, chunk, h, stages_done, ...).
using DecisionObserver = std::function<void(int seed_index, const ChunkTransition& c)>;

// make_horizon builds a fresh horizon policy per seed.
EvalResult Evaluate(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                    const std::function<std::unique_ptr<actor::HorizonPolicy>()>& make_horizon,
                    const EvalOptions& options, const DecisionFeature& feature = nullptr,
                    const DecisionObserver& observer = nullptr);

// The same for a HorizonStrategy (issue 14), built fresh per seed for the
// seed's envs, its pool and its rollout seed. calls_per_episode counts
// denoiser calls (samples per decision included); mean_executed_h is steps
// per adopted chunk.
using StrategyFactory = std::function<std::unique_ptr<actor::HorizonStrategy>(
    int num_envs, ThreadPool* pool, uint64_t seed)>;
EvalResult EvaluateStrategy(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                            const StrategyFactory& make_strategy, const EvalOptions& options);

// point_insert: horizontal distance from the peg to the hole centre (m).
DecisionFeature DistanceToHoleFeature(const actor::Task& task);

// Mean chosen h per distance bin (point_insert: peg-to-hole distance).
struct DistanceProfile {
  std::vector<double> edges = {0.0, 0.01, 0.025, 0.05, 0.1, 1e9};  // metres
  std::vector<double> sum_h, count;
  void Add(const std::vector<std::pair<double, int>>& decisions);
  std::string Json() const;
  std::string Table() const;
};

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_EVALUATE_H_
