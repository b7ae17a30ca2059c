// Small MuJoCo helpers shared by the tasks: owning handles and loading a
// model from an MJCF string generated in code.
#ifndef DEHP_ACTOR_MUJOCO_UTIL_H_
#define DEHP_ACTOR_MUJOCO_UTIL_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "dehp/v1/task.pb.h"
#include "mujoco/mujoco.h"

namespace dehp::actor {

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

// Routes MuJoCo's warnings to stderr (the first few per process) instead of
// its default MUJOCO_LOG.TXT in the working directory; episodes still see
// them through mjData's warning counters. Called by LoadModelFromXml.
void InstallMujocoWarningHandler();

// Compiles an MJCF document held in memory. The error names the task so a
// user who edits a generated model can tell which one failed.
absl::StatusOr<MjModelPtr> LoadModelFromXml(const std::string& task, const std::string& xml);

// Applies a task config's PhysicsConfig overrides to a compiled model and
// returns the physics substeps per control period of control_dt seconds.
// Refuses a timestep that does not divide the period into whole substeps,
// an unknown solver or cone, and out-of-range iterations or tolerance; the
// error names the task and the field.
absl::StatusOr<int> ApplyPhysicsConfig(const std::string& task, const v1::PhysicsConfig& physics,
                                       double control_dt, mjModel* m);

// The simulation state a demo records for replay: time, qpos, qvel, act,
// mocap_pos and mocap_quat (robomimic's flattened MuJoCo state, plus the
// mocap bodies through which these tasks randomise their fixtures).
int SimStateSize(const mjModel* m);
void GetSimState(const mjModel* m, const mjData* d, double* state);
// Sets a state read by GetSimState and recomputes positions and contacts
// (mj_forward), e.g. to render it.
void SetSimState(const mjModel* m, mjData* d, const double* state);

// Sum of the warning counters that end an episode: bad qpos/qvel/qacc/ctrl
// and a full contact or constraint buffer.
int FatalWarningCount(const mjData* d);

// Id of a named object; aborts with a message if the generated model lacks it
// (a programming error, never user input).
int RequireId(const mjModel* m, int type, const char* name);

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_MUJOCO_UTIL_H_
