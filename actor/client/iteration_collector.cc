#include "actor/client/iteration_collector.h"

#include "actor/batched_envs.h"
#include "common/crc32c.h"
#include "common/dehp/obs_bounds.h"

namespace dehp::actor {

CollectedIteration CollectIteration(const Task& task, const diffusion::DiffusionPolicy& policy,
                                    HorizonPolicy* horizon, ThreadPool* pool,
                                    const CollectOptions& o) {
  BatchedEnvs envs(&task, o.envs, o.seed, task.config().action_noise(), pool);
  // an env that blows up ends its episode, rather than send what the learner refuses
  const ObsBounds b = SaneObsBounds(policy.obs_normalizer().min(), policy.obs_normalizer().max());
  envs.SetObservationBounds(b.lo, b.hi);
  Rollout rollout(&envs, &policy, pool, o.seed, o.gamma);
  rollout.Reset();
  CollectedIteration out;
  std::vector<EpisodeSummary> episodes;
  std::vector<int> steps(envs.size(), 0);
  while (envs.num_active() > 0) {
    const size_t before = episodes.size();
    for (int i = 0; i < envs.size(); ++i) steps[i] += envs.active(i);
    rollout.Step(horizon, &out.transitions, &episodes);
    // An env stops at the first episode end after its step budget, so no
    // chunk is left open.
    for (size_t k = before; k < episodes.size(); ++k) {
      const int i = episodes[k].env;
      if (steps[i] >= o.steps_per_env) envs.SetActive(i, false);
    }
  }
  out.tally = EpisodeTally(task.spec().num_stages);
  out.tally.env_steps = envs.total_steps();
  for (const EpisodeSummary& e : episodes) {
    out.tally.AddEpisode(e.success, e.stages_done, task.spec().num_stages);
  }
  return out;
}

uint64_t ActorIterationSeed(uint64_t run_seed, const std::string& actor_id, int64_t version) {
  // splitmix64 finaliser over (run seed, actor, version).
  uint64_t z = run_seed * 0x9E3779B97F4A7C15ull +
               static_cast<uint64_t>(Crc32c(actor_id)) * 0xD1B54A32D192ED03ull +
               static_cast<uint64_t>(version) * 0x8CB92BA72F3D8DD7ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace dehp::actor
