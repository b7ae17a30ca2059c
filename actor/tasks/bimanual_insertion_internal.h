// bimanual_insertion's environment and task classes, shared by the task's two
// files: bimanual_insertion.cc (model, stages, MakeBimanualInsertion) and
// bimanual_insertion_expert.cc (the scripted expert). Not an interface:
// everything else reaches the task through MakeTask (actor/task.h).
//
// The accessors the expert reads are defined here, inline, so that the expert
// compiles them as it did when both lived in one file: its golden trace
// (tests/actor/golden_trace_test.cc) holds its arithmetic to the last bit.
#ifndef DEHP_ACTOR_TASKS_BIMANUAL_INSERTION_INTERNAL_H_
#define DEHP_ACTOR_TASKS_BIMANUAL_INSERTION_INTERNAL_H_

#include <array>
#include <cmath>
#include <memory>

#include "actor/mujoco_util.h"
#include "actor/task.h"
#include "actor/tasks/capsule_arm.h"
#include "dehp/v1/task.pb.h"
#include "mujoco/mujoco.h"

namespace dehp::actor::bimanual_insertion_internal {

inline constexpr int kNumArms = 2;  // 0: syringe arm, 1: needle arm (also the object index)

// Geometry, metres. Both objects have a square 24 x 24 mm section and lie
// along their local x axis.
inline constexpr double kObjHalf = 0.012;
inline constexpr double kGripHalfLen = 0.030;               // grip box / handle half length
inline constexpr double kBoreLen = 0.035;                   // mouth to bore bottom
inline constexpr double kMouthX = kGripHalfLen + kBoreLen;  // syringe frame
inline constexpr double kShaftLen = 0.040;                  // needle capsule's straight part
inline constexpr double kBase[kNumArms][3] = {{0.0, 0.0, 0.0}, {1.1, 0.0, M_PI}};  // x, y, yaw

inline Vec3 Add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 Scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline double Norm(const Vec3& a) { return std::sqrt(Dot(a, a)); }

class BimanualInsertionTask;

// Where the needle tip is relative to the bore: axial > 0 in front of the
// mouth, < 0 inside; radial from the bore axis; angle between the needle's
// tip direction and the bore's inward direction.
struct TipInBore {
  double axial = 0, radial = 0, angle = 0;
};

class BimanualInsertionEnv : public TaskEnv {
 public:
  explicit BimanualInsertionEnv(const BimanualInsertionTask* task);
  void Reset(Rng* rng) override;
  void Observe(float* obs) const override;
  void Control(const float* action) override;
  int StagesDone() const override { return stages_; }
  const mjData* data() const override { return d_.get(); }

  // State the expert and tests read. Object k: 0 syringe, 1 needle.
  const CapsuleArmController& arm(int a) const { return arms_[a]; }
  Vec3 object_pos(int k) const;
  Quat object_quat(int k) const;
  Vec3 object_axis(int k) const;  // local +x in the world
  Vec3 mouth() const;
  Vec3 tip() const;
  TipInBore tip_in_bore() const;
  bool Held(int k) const;

 private:
  [[gnu::always_inline]] inline bool StageReached(int stage) const;

  const BimanualInsertionTask* task_;
  MjDataPtr d_;
  std::array<CapsuleArmController, kNumArms> arms_;
  int stages_ = 0;
};

// The scripted expert (bimanual_insertion_expert.cc).
std::unique_ptr<Expert> NewBimanualInsertionExpert(const BimanualInsertionTask* task);

class BimanualInsertionTask : public Task {
 public:
  BimanualInsertionTask(const v1::TaskConfig& config, MjModelPtr model, int substeps);
  const TaskSpec& spec() const override { return spec_; }
  const mjModel* model() const override { return model_.get(); }
  const v1::TaskConfig& config() const override { return config_; }
  std::unique_ptr<TaskEnv> NewEnv() const override {
    return std::make_unique<BimanualInsertionEnv>(this);
  }
  std::unique_ptr<Expert> NewExpert() const override { return NewBimanualInsertionExpert(this); }

  const CapsuleArmIds& arm_ids(int a) const { return arm_ids_[a]; }
  const CapsuleArmLimits& limits(int a) const { return limits_[a]; }
  int finger_body(int a, int i) const { return finger_body_[a][i]; }
  int object_body(int k) const { return object_body_[k]; }
  int object_qpos(int k) const { return object_qpos_[k]; }
  double opening() const { return opening_; }
  double tip_radius() const { return tip_radius_; }
  double jitter() const { return jitter_; }
  double yaw_range() const { return yaw_range_; }
  double insert_depth() const { return insert_depth_; }
  double align_tol() const { return align_tol_; }
  double chamfer() const { return chamfer_; }
  double meet_yaw() const { return meet_yaw_; }      // rad
  double meet_pitch() const { return meet_pitch_; }  // rad

 private:
  v1::TaskConfig config_;
  MjModelPtr model_;
  TaskSpec spec_;
  std::array<CapsuleArmIds, kNumArms> arm_ids_{};
  std::array<CapsuleArmLimits, kNumArms> limits_{};
  int finger_body_[kNumArms][2] = {{0}}, object_body_[kNumArms] = {0}, object_qpos_[kNumArms] = {0};
  double opening_ = 0, tip_radius_ = 0, jitter_ = 0, yaw_range_ = 0, insert_depth_ = 0,
         align_tol_ = 0, chamfer_ = 0, meet_yaw_ = 0, meet_pitch_ = 0;
};

inline Vec3 BimanualInsertionEnv::object_pos(int k) const {
  const mjtNum* q = d_->qpos + task_->object_qpos(k);
  return {q[0], q[1], q[2]};
}

inline Quat BimanualInsertionEnv::object_quat(int k) const {
  const mjtNum* q = d_->qpos + task_->object_qpos(k) + 3;
  const double s = q[0] < 0 ? -1.0 : 1.0;  // q and -q are the same rotation
  return {s * q[0], s * q[1], s * q[2], s * q[3]};
}

inline Vec3 BimanualInsertionEnv::object_axis(int k) const {
  const Quat q = object_quat(k);
  const mjtNum x[3] = {1, 0, 0};
  Vec3 u;
  mju_rotVecQuat(u.data(), x, q.data());
  return u;
}

inline Vec3 BimanualInsertionEnv::mouth() const {
  return Add(object_pos(0), Scale(object_axis(0), kMouthX));
}

inline Vec3 BimanualInsertionEnv::tip() const {
  return Add(object_pos(1),
             Scale(object_axis(1), -(kGripHalfLen + kShaftLen + task_->tip_radius())));
}

inline TipInBore BimanualInsertionEnv::tip_in_bore() const {
  const Vec3 u = object_axis(0), v = Sub(tip(), mouth());
  TipInBore t;
  t.axial = Dot(v, u);
  t.radial = Norm(Sub(v, Scale(u, t.axial)));
  t.angle = AngleBetween(Scale(object_axis(1), -1.0), Scale(u, -1.0));
  return t;
}

}  // namespace dehp::actor::bimanual_insertion_internal

#endif  // DEHP_ACTOR_TASKS_BIMANUAL_INSERTION_INTERNAL_H_
