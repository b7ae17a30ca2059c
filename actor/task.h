// The task contract shared by every MuJoCo task, its scripted expert and the
// batched runner.
//
// A Task is immutable and shared: it owns the compiled mjModel and the spec.
// Each environment owns a TaskEnv (its mjData and task state, e.g. where the
// hole is) made by Task::NewEnv. Randomisation that differs between envs
// lives in per-mjData state (mocap bodies, qpos), so one mjModel serves all.
//
// Actions are normalised: every component in [-1, 1], scaled to physical
// limits by the task's controller. Env (env.h) adds action noise, counts
// steps and turns the task's flags into a Gymnasium-like step result.
#ifndef DEHP_ACTOR_TASK_H_
#define DEHP_ACTOR_TASK_H_

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "common/chunk_shape.h"
#include "common/rng.h"
#include "dehp/v1/task.pb.h"
#include "mujoco/mujoco.h"

namespace dehp::actor {

// The task's chunk shape (obs_dim, action_dim, H: common/chunk_shape.h), and
// its facts.
struct TaskSpec : ChunkShape {
  std::string name;
  int max_steps = 0;        // episode time limit, control steps
  int num_stages = 1;       // sequential sub-goals; success = all done
  int substeps = 1;         // physics steps per control step
  double control_dt = 0.0;  // seconds per control step
  // Range of the reward of one control step (every task here: 1 on the step
  // that completes the last stage, else 0); the learner refuses transitions
  // whose discounted chunk reward lies outside what this range can give.
  double reward_min = 0.0, reward_max = 1.0;
  // Named slices of the observation, in order, sizes summing to obs_dim
  // (the obs/<key> datasets of a demo file, as robomimic names them).
  std::vector<std::pair<std::string, int>> obs_keys;
};

// Sets spec's name, stage count and episode limit from the facts every
// process agrees on (common/dehp/task_setup.h). For task constructors:
// MakeTask has already checked the name and max_steps.
void SetTaskFacts(const v1::TaskConfig& config, TaskSpec* spec);

class TaskEnv {
 public:
  virtual ~TaskEnv() = default;
  // Draws this episode's randomisation from rng and puts the simulation in
  // its initial state.
  virtual void Reset(Rng* rng) = 0;
  // obs: spec().obs_dim floats.
  virtual void Observe(float* obs) const = 0;
  // Applies one normalised action (already noised and clipped) and advances
  // the simulation by one control step.
  virtual void Control(const float* action) = 0;
  // Number of stages completed so far, in order (0..num_stages). Stages are
  // latched: once done they stay done for the episode.
  virtual int StagesDone() const = 0;
  // An unrecoverable failure that ends the episode without reward (e.g. the
  // peg struck the rim in a task configured to treat that as damage).
  virtual bool Failed() const { return false; }
  virtual const mjData* data() const = 0;
};

class Expert {
 public:
  virtual ~Expert() = default;
  // Starts a new episode on env (already reset); rng randomises waypoints.
  virtual void Reset(const TaskEnv& env, Rng* rng) = 0;
  // The expert's normalised action for env's current state.
  virtual void Act(const TaskEnv& env, float* action) = 0;
};

class Task {
 public:
  virtual ~Task() = default;
  virtual const TaskSpec& spec() const = 0;
  virtual const mjModel* model() const = 0;
  virtual std::unique_ptr<TaskEnv> NewEnv() const = 0;
  virtual std::unique_ptr<Expert> NewExpert() const = 0;
  // The config this task was built from (with defaults resolved).
  virtual const v1::TaskConfig& config() const = 0;
};

// Builds the task the config names; unknown names and out-of-range values
// return INVALID_ARGUMENT naming the field.
absl::StatusOr<std::unique_ptr<Task>> MakeTask(const v1::TaskConfig& config);

// Task names MakeTask accepts, for --help and error messages.
const char* KnownTaskNames();

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_TASK_H_
