// multi_insertion's environment and task classes, shared by the task's two
// files: multi_insertion.cc (model, control loop, stages, MakeMultiInsertion)
// and multi_insertion_expert.cc (the scripted expert). Not an interface:
// everything else reaches the task through MakeTask (actor/task.h).
//
// The accessors the expert reads are defined here, inline, so that the expert
// compiles them as it did when both lived in one file: the published numbers
// depend on the experts' arithmetic to the last bit
// (tests/actor/golden_trace_test.cc).
#ifndef DEHP_ACTOR_TASKS_MULTI_INSERTION_INTERNAL_H_
#define DEHP_ACTOR_TASKS_MULTI_INSERTION_INTERNAL_H_

#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "actor/mujoco_util.h"
#include "actor/task.h"
#include "actor/tasks/capsule_arm.h"
#include "dehp/v1/task.pb.h"
#include "mujoco/mujoco.h"

namespace dehp::actor::multi_insertion_internal {

inline constexpr int kNumPegs = 3;
inline constexpr int kArmDofs = 7;
static_assert(kArmDofs == kCapsuleArmJoints, "multi_insertion drives the capsule arm");
// Geometry, metres. The table surface is z = 0.
inline constexpr double kPegHalf = 0.010;
inline constexpr double kPegHalfHeight = 0.035;
inline constexpr double kFixtureHeight = 0.025;  // = hole depth

class MultiInsertionTask;

class MultiInsertionEnv : public TaskEnv {
 public:
  explicit MultiInsertionEnv(const MultiInsertionTask* task);
  void Reset(Rng* rng) override;
  void Observe(float* obs) const override;
  void Control(const float* action) override;
  int StagesDone() const override { return stages_; }
  const mjData* data() const override { return d_.get(); }

  // State the expert and tests read.
  const EeState& ee() const { return arm_.ee(); }
  const Vec3& target_pos() const { return arm_.target_pos(); }
  const Quat& target_quat() const { return arm_.target_quat(); }
  Vec3 peg_pos(int k) const;
  Quat peg_quat(int k) const;
  Vec3 peg_bottom(int k) const;
  double peg_yaw(int k) const;
  const std::array<double, 2>& hole(int k) const { return hole_[k]; }
  double finger_opening() const;

 private:
  [[gnu::always_inline]] inline bool Inserted(int k) const;

  const MultiInsertionTask* task_;
  MjDataPtr d_;
  CapsuleArmController arm_;
  std::array<std::array<double, 2>, kNumPegs> hole_{};
  int stages_ = 0;
};

// The scripted expert (multi_insertion_expert.cc).
std::unique_ptr<Expert> NewMultiInsertionExpert(const MultiInsertionTask* task);

class MultiInsertionTask : public Task {
 public:
  MultiInsertionTask(const v1::TaskConfig& config, MjModelPtr model, int substeps);
  const TaskSpec& spec() const override { return spec_; }
  const mjModel* model() const override { return model_.get(); }
  const v1::TaskConfig& config() const override { return config_; }
  std::unique_ptr<TaskEnv> NewEnv() const override {
    return std::make_unique<MultiInsertionEnv>(this);
  }
  std::unique_ptr<Expert> NewExpert() const override { return NewMultiInsertionExpert(this); }

  int site() const { return site_; }
  const CapsuleArmIds& arm_ids() const { return arm_ids_; }
  const CapsuleArmLimits& arm_limits() const { return arm_limits_; }
  int peg_qpos(int k) const { return peg_qpos_[k]; }
  int hole_mocap(int k) const { return hole_mocap_[k]; }
  int finger_qpos(int i) const { return finger_qpos_[i]; }
  double hole_width(int k) const { return hole_width_[k]; }
  double max_step() const { return max_step_; }
  double max_rot() const { return max_rot_; }
  double jitter() const { return jitter_; }
  double yaw_range() const { return yaw_range_; }

 private:
  v1::TaskConfig config_;
  MjModelPtr model_;
  TaskSpec spec_;
  int site_ = -1;
  CapsuleArmIds arm_ids_;
  CapsuleArmLimits arm_limits_;
  int peg_qpos_[kNumPegs] = {0}, hole_mocap_[kNumPegs] = {0}, finger_qpos_[2] = {0};
  double hole_width_[kNumPegs] = {0};
  double max_step_ = 0, max_rot_ = 0, jitter_ = 0, yaw_range_ = 0;
};

inline Vec3 MultiInsertionEnv::peg_pos(int k) const {
  const mjtNum* q = d_->qpos + task_->peg_qpos(k);
  return {q[0], q[1], q[2]};
}

inline Quat MultiInsertionEnv::peg_quat(int k) const {
  const mjtNum* q = d_->qpos + task_->peg_qpos(k) + 3;
  const double s = q[0] < 0 ? -1.0 : 1.0;  // q and -q are the same rotation
  return {s * q[0], s * q[1], s * q[2], s * q[3]};
}

inline Vec3 MultiInsertionEnv::peg_bottom(int k) const {
  const Quat q = peg_quat(k);
  const mjtNum down[3] = {0, 0, -kPegHalfHeight};
  mjtNum off[3];
  mju_rotVecQuat(off, down, q.data());
  const Vec3 p = peg_pos(k);
  return {p[0] + off[0], p[1] + off[1], p[2] + off[2]};
}

inline double MultiInsertionEnv::peg_yaw(int k) const {
  const Quat q = peg_quat(k);
  mjtNum r[9];
  mju_quat2Mat(r, q.data());
  return std::atan2(r[3], r[0]);
}

inline double MultiInsertionEnv::finger_opening() const {
  return d_->qpos[task_->finger_qpos(0)] + d_->qpos[task_->finger_qpos(1)];
}

}  // namespace dehp::actor::multi_insertion_internal

#endif  // DEHP_ACTOR_TASKS_MULTI_INSERTION_INTERNAL_H_
