// B environments of one task stepped together on a fixed thread pool, each
// with an action queue so that envs can execute different numbers of actions
// per chunk (DEHP's variable execution horizon).
//
// Env i draws everything (resets, action noise) from its own stream
// Rng(seed, i), and envs never share mutable state, so results are identical
// for any thread count. Episodes reset automatically: after Step, an env whose
// episode ended shows the done result, the episode's last observation in
// final_obs(), a fresh first observation in obs() and an empty queue.
//
// Thread-safety: call a BatchedEnvs from one thread at a time; it runs the
// envs on its pool internally (ResetAll, Step), each env on one worker.
#ifndef DEHP_ACTOR_BATCHED_ENVS_H_
#define DEHP_ACTOR_BATCHED_ENVS_H_

#include <cstdint>
#include <deque>
#include <memory>
#include <vector>

#include "actor/env.h"
#include "actor/task.h"
#include "common/rng.h"
#include "common/thread_pool.h"

namespace dehp::actor {

class BatchedEnvs {
 public:
  // pool is borrowed; it must outlive this object.
  BatchedEnvs(const Task* task, int num_envs, uint64_t seed, double action_noise, ThreadPool* pool);

  // Resets every env (in parallel) and clears every queue.
  void ResetAll();
  // Env::SetObservationBounds on every env.
  void SetObservationBounds(const std::vector<float>& lo, const std::vector<float>& hi);

  int size() const { return static_cast<int>(envs_.size()); }
  const TaskSpec& spec() const { return task_->spec(); }

  // Current observation of env i (obs_dim floats).
  const float* obs(int i) const { return &obs_[static_cast<size_t>(i) * spec().obs_dim]; }
  // The last observation of the episode env i just finished (valid when
  // result(i).done() after the latest Step).
  const float* final_obs(int i) const {
    return &final_obs_[static_cast<size_t>(i) * spec().obs_dim];
  }

  // Envs whose action queue is empty and so need a new chunk, ascending.
  std::vector<int> NeedsChunk() const;
  // Appends `count` actions (count x action_dim floats, row-major) to env i.
  void Enqueue(int i, const float* actions, int count);
  int queued(int i) const { return static_cast<int>(queues_[i].size()); }
  // Env i's queued actions, oldest first (queued(i) x action_dim floats).
  void CopyQueue(int i, std::vector<float>* out) const {
    out->clear();
    for (const std::vector<float>& a : queues_[i]) out->insert(out->end(), a.begin(), a.end());
  }
  // Drops whatever env i still has queued.
  void ClearQueue(int i) { queues_[i].clear(); }

  // Pops one action per active env and advances those envs by one control
  // step. Every active env's queue must be non-empty (aborts otherwise: a
  // programming error). Inactive envs stand still.
  void Step();
  // Envs start active; an inactive env is skipped by Step and NeedsChunk.
  void SetActive(int i, bool active) { active_[i] = active; }
  bool active(int i) const { return active_[i]; }
  int num_active() const;

  const StepResult& result(int i) const { return results_[i]; }
  // Steps taken in env i's current episode, and episodes it has finished.
  int t(int i) const { return envs_[i]->t(); }
  int64_t episodes_done(int i) const { return episodes_done_[i]; }
  const Env& env(int i) const { return *envs_[i]; }
  Rng* rng(int i) { return &rngs_[i]; }
  // Episodes truncated by a MuJoCo warning, all envs.
  int64_t warning_episodes() const;
  int64_t total_steps() const { return total_steps_; }

 private:
  const Task* task_;
  ThreadPool* pool_;
  std::vector<std::unique_ptr<Env>> envs_;
  std::vector<Rng> rngs_;
  std::vector<std::deque<std::vector<float>>> queues_;
  std::vector<float> obs_, final_obs_;
  std::vector<StepResult> results_;
  std::vector<int64_t> episodes_done_;
  std::vector<char> active_;
  int64_t total_steps_ = 0;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_BATCHED_ENVS_H_
