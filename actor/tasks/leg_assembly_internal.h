// leg_assembly's constants, environment and task classes, shared by the
// task's two files: leg_assembly.cc (model, environment, stages,
// MakeLegAssembly) and leg_assembly_expert.cc (the scripted expert). Not an
// interface: everything else reaches the task through MakeTask (actor/task.h).
#ifndef DEHP_ACTOR_TASKS_LEG_ASSEMBLY_INTERNAL_H_
#define DEHP_ACTOR_TASKS_LEG_ASSEMBLY_INTERNAL_H_

#include <cmath>
#include <memory>

#include "actor/mujoco_util.h"
#include "actor/task.h"
#include "actor/tasks/capsule_arm.h"
#include "dehp/v1/task.pb.h"
#include "mujoco/mujoco.h"

namespace dehp::actor::leg_assembly_internal {

inline constexpr int kNumStages = 3;
inline constexpr double kTimestep = 0.002;
inline constexpr int kSubsteps = 20;  // 25 Hz control
inline constexpr int kObsDim = kCapsuleArmObsDim + 3 * 7;
inline constexpr int kActionDim = 10;

// Geometry, metres.
inline constexpr double kLegHalf = 0.012;     // half side of the leg's square section
inline constexpr double kLegHalfLen = 0.050;  // half length
inline constexpr double kLegMass = 0.06;      // kg
inline constexpr double kTopHalf = 0.070;     // tabletop half side
inline constexpr double kTopHeight = 0.040;
inline constexpr double kBoreApothem = 0.0195;
inline constexpr double kBoreOuter = 0.045;  // the bore's slabs reach this apothem
inline constexpr double kFloorZ = 0.014;     // recess floor, tabletop frame, at angle 0
inline constexpr double kKeyDepth = 0.015;
inline constexpr double kKeyWall = 0.003;
inline constexpr double kInsertMass = 0.02;  // kg
inline constexpr double kLiftZ = 0.030;      // stage 1: centre this far above rest
inline constexpr double kSeatedZ = 0.010;    // stage 2: bottom at most this above the floor
inline constexpr double kSeatedRadial = 0.003;
inline constexpr double kSeatedTilt = 8.0 * M_PI / 180.0;

inline constexpr double kLegNominal[2] = {0.40, 0.16};
inline constexpr double kTopNominal[2] = {0.55, -0.10};
inline constexpr double kTargetLo[3] = {0.15, -0.40, 0.02};
inline constexpr double kTargetHi[3] = {0.80, 0.40, 0.45};

inline Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

// Wraps an angle to [-pi, pi].
inline double WrapPi(double a) { return std::remainder(a, 2 * M_PI); }

// Yaw of a body frame (its x axis about world z).
inline double YawOf(const double* mat) { return std::atan2(mat[3], mat[0]); }

class LegAssemblyTask;

// The scripted expert (leg_assembly_expert.cc).
std::unique_ptr<Expert> NewLegAssemblyExpert(const LegAssemblyTask* task);

class LegAssemblyEnv : public TaskEnv {
 public:
  explicit LegAssemblyEnv(const LegAssemblyTask* task);
  void Reset(Rng* rng) override;
  void Observe(float* obs) const override;
  void Control(const float* action) override;
  int StagesDone() const override { return stages_; }
  const mjData* data() const override { return d_.get(); }

  // State the expert reads.
  const CapsuleArmController& arm() const { return arm_; }
  Vec3 leg_pos() const;
  Quat leg_quat() const;
  Vec3 leg_axis() const;    // the leg's local +z in the world
  Vec3 leg_bottom() const;  // centre of its bottom face
  Vec3 insert_pos() const;  // the recess floor's centre
  double insert_yaw() const;
  double insert_angle() const;  // turned so far, rad
  bool Held() const;
  bool Seated() const;

 private:
  bool StageReached(int stage) const;

  const LegAssemblyTask* task_;
  MjDataPtr d_;
  CapsuleArmController arm_;
  int stages_ = 0;
};

class LegAssemblyTask : public Task {
 public:
  LegAssemblyTask(const v1::TaskConfig& config, MjModelPtr model, int substeps);
  const TaskSpec& spec() const override { return spec_; }
  const mjModel* model() const override { return model_.get(); }
  const v1::TaskConfig& config() const override { return config_; }
  std::unique_ptr<TaskEnv> NewEnv() const override {
    return std::make_unique<LegAssemblyEnv>(this);
  }
  std::unique_ptr<Expert> NewExpert() const override { return NewLegAssemblyExpert(this); }

  const CapsuleArmIds& arm_ids() const { return arm_ids_; }
  const CapsuleArmLimits& limits() const { return limits_; }
  int finger_body(int i) const { return finger_body_[i]; }
  int leg_body() const { return leg_body_; }
  int leg_qpos() const { return leg_qpos_; }
  int top_mocap() const { return top_mocap_; }
  int insert_body() const { return insert_body_; }
  int turn_qpos() const { return turn_qpos_; }
  double jitter() const { return jitter_; }
  double leg_yaw_range() const { return leg_yaw_; }
  double table_yaw_range() const { return table_yaw_; }
  double turns_angle() const { return turns_angle_; }  // rad
  double key_width() const { return key_width_; }

 private:
  v1::TaskConfig config_;
  MjModelPtr model_;
  TaskSpec spec_;
  CapsuleArmIds arm_ids_;
  CapsuleArmLimits limits_;
  int finger_body_[2] = {0, 0}, leg_body_ = 0, leg_qpos_ = 0, top_mocap_ = 0, insert_body_ = 0,
      turn_qpos_ = 0;
  double jitter_ = 0, leg_yaw_ = 0, table_yaw_ = 0, turns_angle_ = 0, key_width_ = 0;
};

}  // namespace dehp::actor::leg_assembly_internal

#endif  // DEHP_ACTOR_TASKS_LEG_ASSEMBLY_INTERNAL_H_
