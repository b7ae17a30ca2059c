// One actor iteration of sync-mode DEHP training, the same collection
// protocol as `dehp train-local`: fresh episodes in `envs` envs seeded from
// one seed, each env runs steps_per_env steps and then finishes its current
// episode. The output depends only on the seed and the head, not on the
// thread count.
#ifndef DEHP_ACTOR_CLIENT_ITERATION_COLLECTOR_H_
#define DEHP_ACTOR_CLIENT_ITERATION_COLLECTOR_H_

#include <cstdint>
#include <string>
#include <vector>

#include "actor/rollout.h"
#include "actor/task.h"
#include "common/dehp/chunk_transition.h"
#include "common/dehp/episode_tally.h"
#include "common/diffusion/policy.h"
#include "common/thread_pool.h"

namespace dehp::actor {

struct CollectOptions {
  int envs = 0;
  int steps_per_env = 0;
  uint64_t seed = 0;
  double gamma = 0.0;  // discounts R_k inside a chunk
};

struct CollectedIteration {
  std::vector<ChunkTransition> transitions;  // each env's chunks in order
  EpisodeTally tally;                        // the episodes that ended, and every env step
};

CollectedIteration CollectIteration(const Task& task, const diffusion::DiffusionPolicy& policy,
                                    HorizonPolicy* horizon, ThreadPool* pool,
                                    const CollectOptions& options);

// The seed of actor `actor_id`'s iteration at head version `version` for a
// run seeded with `run_seed`: distinct actors and versions draw unrelated
// episodes, and a restarted actor redraws exactly the same ones.
uint64_t ActorIterationSeed(uint64_t run_seed, const std::string& actor_id, int64_t version);

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_CLIENT_ITERATION_COLLECTOR_H_
