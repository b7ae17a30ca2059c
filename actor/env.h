// Gymnasium-like wrapper over a TaskEnv: reset -> obs; step(action) -> obs,
// reward, terminated, truncated, info (stages). Adds the execution-time action
// noise from the env's own RNG, enforces the time limit and turns MuJoCo
// warnings (bad qpos/qvel/qacc, full contact buffers) into a truncation. The
// state after such a warning is not the task's (MuJoCo may have reset it, or it
// holds the blown-up values), so that step reports the last observation before
// it: a truncated transition bootstraps from a state the episode really reached,
// and no peer ever sees a blown-up observation.
//
// Thread-safety: an Env is not thread-safe; one thread uses it at a time.
// Different Envs of one Task may step on different threads at once (the
// Task and its mjModel are read-only; each Env owns its mjData).
#ifndef DEHP_ACTOR_ENV_H_
#define DEHP_ACTOR_ENV_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "actor/task.h"
#include "common/rng.h"

namespace dehp::actor {

struct StepResult {
  float reward = 0.0f;      // 1 on full success (which terminates), else 0
  bool terminated = false;  // absorbing end: success, or a task failure (no bootstrap)
  bool success = false;     // all stages done (reward 1)
  bool truncated = false;   // time limit or a MuJoCo warning
  bool warning = false;     // the truncation came from a MuJoCo warning
  int stages_done = 0;      // info: stages completed so far
  bool done() const { return terminated || truncated; }
};

class Env {
 public:
  // action_noise: std of the Gaussian added to each normalised component.
  Env(const Task* task, double action_noise);

  // Starts an episode with randomisation drawn from rng (which the caller
  // owns and keeps for the step noise, see Step). Writes the first obs.
  void Reset(Rng* rng, float* obs);
  // Executes one action: noise from rng, clip to [-1, 1], one control step.
  // Writes the obs after it, or after a MuJoCo warning the obs before it.
  StepResult Step(const float* action, Rng* rng, float* obs);

  // From the next step on, an observation outside [lo, hi] (one entry per obs
  // dimension; common/dehp/obs_bounds.h) ends the episode as a MuJoCo warning
  // does: a state the simulation blew up into without MuJoCo noticing (a body
  // at ~1000 m/s). Empty (the default): unchecked.
  void SetObservationBounds(std::vector<float> lo, std::vector<float> hi);

  int t() const { return t_; }
  const Task& task() const { return *task_; }
  const TaskEnv& task_env() const { return *env_; }
  // Episodes ended by a MuJoCo warning since construction.
  int64_t warning_episodes() const { return warning_episodes_; }

 private:
  const Task* task_;
  std::unique_ptr<TaskEnv> env_;
  double action_noise_;
  int t_ = 0;
  int64_t warning_episodes_ = 0;
  std::vector<float> noisy_;
  std::vector<float> last_obs_;  // the latest observation written (Reset or Step)
  std::vector<float> obs_lo_, obs_hi_;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_ENV_H_
