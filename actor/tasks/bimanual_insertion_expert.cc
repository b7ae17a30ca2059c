// bimanual_insertion's scripted expert: each arm picks up its object, the
// syringe arm holds the mouth at a meeting point, the needle arm aligns the
// tip and pushes it in (bimanual_insertion.h).
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "actor/task.h"
#include "actor/tasks/bimanual_insertion_internal.h"
#include "actor/tasks/capsule_arm.h"
#include "common/rng.h"
#include "mujoco/mujoco.h"

namespace dehp::actor::bimanual_insertion_internal {
namespace {

// Wraps an angle to [-pi/2, pi/2]: the gripper looks the same every 180°.
double WrapHalf(double a) { return a - M_PI * std::round(a / M_PI); }

class BimanualInsertionExpert : public Expert {
 public:
  explicit BimanualInsertionExpert(const BimanualInsertionTask* task) : task_(task) {}
  void Reset(const TaskEnv& env, Rng* rng) override;
  void Act(const TaskEnv& env, float* action) override;

 private:
  enum class Phase { kApproach, kDescend, kClose, kLift, kCarry, kHold, kAlign, kInsert };
  struct ArmState {
    Phase phase = Phase::kApproach;
    int steps = 0;           // control steps in this phase
    double yaw = 0;          // hand yaw held through the grasp
    double travel_z = 0;     // grasp-site height while moving, m
    double grasp_above = 0;  // grasp site above the object centre, m
    int close_steps = 0;
  };
  static void Enter(ArmState* s, Phase p) {
    s->phase = p;
    s->steps = 0;
  }
  // Pick-up phases shared by both arms; returns true while arm a is in one.
  bool PickUp(const BimanualInsertionEnv& e, int a, Vec3* step, Quat* want, double* grip);
  void ActSyringeArm(const BimanualInsertionEnv& e, float* action);
  void ActNeedleArm(const BimanualInsertionEnv& e, float* action);

  const BimanualInsertionTask* task_;
  std::array<ArmState, kNumArms> arm_{};
  Vec3 meet_{};              // where the syringe arm holds the mouth, m
  Vec3 meet_axis_{1, 0, 0};  // and the direction its bore then points
  double standoff_ = 0;      // tip in front of the mouth before pushing, m
  Vec3 hold_tgt_{};          // syringe-arm target while it holds the mouth still
  Vec3 insert_tgt_{};        // needle-arm target (lateral part) while pushing
  double insert_best_ = 0;   // deepest tip axial position so far in this push, m
  int insert_stall_ = 0;     // control steps since it last got 0.5 mm deeper
};

void BimanualInsertionExpert::Reset(const TaskEnv& /*env*/, Rng* rng) {
  for (ArmState& s : arm_) {
    s = ArmState{};
    s.travel_z = 0.15 + 0.03 * rng->Uniform();
    s.grasp_above = 0.006 + 0.004 * rng->Uniform();
    s.close_steps = 5 + static_cast<int>(rng->UniformInt(3));
  }
  meet_ = {0.55 + 0.02 * (rng->Uniform() - 0.5), 0.04 * (rng->Uniform() - 0.5),
           0.20 + 0.04 * rng->Uniform()};
  standoff_ = 0.008 + 0.006 * rng->Uniform();
  // A tilted meeting draws after everything else, so that the straight one
  // (both ranges 0) replays the published traces.
  meet_axis_ = {1, 0, 0};
  if (task_->meet_yaw() > 0 || task_->meet_pitch() > 0) {
    const double yaw = (2 * rng->Uniform() - 1) * task_->meet_yaw();
    const double pitch = (2 * rng->Uniform() - 1) * task_->meet_pitch();
    meet_axis_ = {std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                  std::sin(pitch)};
  }
}

bool BimanualInsertionExpert::PickUp(const BimanualInsertionEnv& e, int a, Vec3* step, Quat* want,
                                     double* grip) {
  ArmState& s = arm_[a];
  const CapsuleArmController& arm = e.arm(a);
  const EeState& ee = arm.ee();
  const Vec3& tgt = arm.target_pos();
  const Vec3 p = e.object_pos(a), u = e.object_axis(a);
  // Grasp across the object, at the hand yaw nearest the arm's own heading.
  const double home_yaw = kBase[a][2];
  const double grasp_yaw = home_yaw + WrapHalf(std::atan2(u[1], u[0]) - home_yaw);
  const double hand_yaw = std::atan2(-ee.mat[1], ee.mat[4]);
  const double dxy = std::hypot(ee.pos[0] - p[0], ee.pos[1] - p[1]);
  if (s.phase != Phase::kApproach && s.phase != Phase::kDescend && s.phase != Phase::kClose &&
      s.phase != Phase::kLift) {
    return false;
  }
  Vec3 goal = tgt;
  *grip = -1.0;
  switch (s.phase) {
    case Phase::kApproach:
      s.yaw = grasp_yaw;
      goal = {p[0], p[1], s.travel_z};
      // Only come down once over the object.
      if (dxy < 0.03) goal[2] = std::max(p[2] + 0.04, ee.pos[2] - 0.01);
      if (dxy < 0.004 && std::abs(WrapHalf(hand_yaw - s.yaw)) < 0.05) Enter(&s, Phase::kDescend);
      break;
    case Phase::kDescend: {
      s.yaw = grasp_yaw;
      const double grasp_z = p[2] + s.grasp_above;
      goal = {p[0], p[1], dxy < 0.003 ? grasp_z : ee.pos[2]};
      if (std::abs(ee.pos[2] - grasp_z) < 0.003 && dxy < 0.003) Enter(&s, Phase::kClose);
      break;
    }
    case Phase::kClose:
      *grip = 1.0;
      if (s.steps >= s.close_steps) Enter(&s, Phase::kLift);
      break;
    case Phase::kLift:
      *grip = 1.0;
      goal = {tgt[0], tgt[1], s.travel_z};
      if (ee.pos[2] > s.travel_z - 0.01) {
        const double open = arm.FingerOpening(e.data());
        const bool held = open > 2 * kObjHalf - 0.003 && open < 2 * kObjHalf + 0.004 && p[2] > 0.03;
        Enter(&s, held ? Phase::kCarry : Phase::kApproach);
      }
      break;
    default:
      break;
  }
  *want = DownQuat(s.yaw);
  *step = Sub(goal, tgt);
  return true;
}

void BimanualInsertionExpert::ActSyringeArm(const BimanualInsertionEnv& e, float* action) {
  ArmState& s = arm_[0];
  const CapsuleArmController& arm = e.arm(0);
  const EeState& ee = arm.ee();
  Vec3 step{};
  Quat want{};
  double grip = 1.0;
  if (!PickUp(e, 0, &step, &want, &grip)) {
    const Vec3 u = e.object_axis(0), mouth = e.mouth();
    want = AxisAligningHandQuat(u, meet_axis_, ee.quat);
    const bool dropped = Norm(Sub(e.object_pos(0), ee.pos)) > 0.03;
    if (s.phase == Phase::kCarry) {
      // Carry the mouth to the meeting point, the bore's axis onto the
      // meeting axis.
      step = Sub(Add(meet_, Sub(ee.pos, mouth)), arm.target_pos());
      const double speed = Norm(ee.linvel);
      if (Norm(Sub(mouth, meet_)) < 0.004 && AngleBetween(u, meet_axis_) < 0.03 && speed < 0.03) {
        hold_tgt_ = arm.target_pos();
        Enter(&s, Phase::kHold);
      }
    } else {
      // Hold a fixed target, undoing any drift the action noise adds.
      step = Sub(hold_tgt_, arm.target_pos());
    }
    if (dropped) Enter(&s, Phase::kApproach);
  }
  ArmAction(arm, step, want, grip, action);
}

void BimanualInsertionExpert::ActNeedleArm(const BimanualInsertionEnv& e, float* action) {
  ArmState& s = arm_[1];
  const CapsuleArmController& arm = e.arm(1);
  const EeState& ee = arm.ee();
  const Vec3& tgt = arm.target_pos();
  Vec3 step{};
  Quat want{};
  double grip = 1.0;
  if (!PickUp(e, 1, &step, &want, &grip)) {
    const bool syringe_ready = arm_[0].phase == Phase::kHold;
    const Vec3 u = e.object_axis(0), mouth = e.mouth(), tip = e.tip();
    const Vec3 needle_dir = Scale(e.object_axis(1), -1.0);  // toward the tip
    const Vec3 inward = Scale(u, -1.0);
    const TipInBore t = e.tip_in_bore();
    const Vec3 lateral = Sub(Sub(tip, mouth), Scale(u, t.axial));  // tip off the axis
    switch (s.phase) {
      case Phase::kCarry: {
        // The tip to a staging point in front of the meeting point.
        want = AxisAligningHandQuat(needle_dir, Sub({0, 0, 0}, meet_axis_), ee.quat);
        const Vec3 stage = Add(meet_, Scale(meet_axis_, 0.05));
        step = Sub(Add(stage, Sub(ee.pos, tip)), tgt);
        if (syringe_ready && Norm(Sub(tip, stage)) < 0.01) Enter(&s, Phase::kAlign);
        break;
      }
      case Phase::kAlign: {
        want = AxisAligningHandQuat(needle_dir, inward, ee.quat);
        // Integrate the lateral error (it absorbs the sag of the held
        // needle); set the axial standoff directly.
        const double axial_goal = Dot(Sub(ee.pos, tgt), u) + (standoff_ - t.axial);
        step = Add(Scale(lateral, -0.5), Scale(u, axial_goal));
        // The tolerance grows with time so that action noise cannot stall
        // it, up to half the radial clearance plus half the chamfer (the
        // chamfer guides a compliant tip in).
        const double clearance = task_->opening() - task_->tip_radius();
        const double tol = std::min(0.0004 + 0.00003 * s.steps,
                                    std::max(0.0005, 0.5 * (clearance + task_->chamfer())));
        if (!syringe_ready) {
          Enter(&s, Phase::kCarry);
        } else if (t.radial < tol && std::abs(t.axial - standoff_) < 0.003 &&
                   AngleBetween(needle_dir, inward) < 0.02 && Norm(ee.linvel) < 0.03) {
          insert_tgt_ = tgt;
          insert_best_ = t.axial;
          insert_stall_ = 0;
          Enter(&s, Phase::kInsert);
        }
        break;
      }
      case Phase::kInsert: {
        want = AxisAligningHandQuat(needle_dir, inward, ee.quat);
        // Keep correcting the lateral error until the tip is in the mouth;
        // the axial target a small lead (about 15 N) past the hand.
        if (t.axial > 0) insert_tgt_ = Add(insert_tgt_, Scale(lateral, -0.5));
        const Vec3 goal = Add(insert_tgt_, Scale(u, Dot(Sub(ee.pos, insert_tgt_), u) - 0.008));
        step = Sub(goal, tgt);
        if (t.axial < insert_best_ - 0.0005) {
          insert_best_ = t.axial;
          insert_stall_ = 0;
        } else {
          ++insert_stall_;
        }
        // Jammed on the mouth or tipped in the fingers: back out, align again.
        if (!syringe_ready || insert_stall_ > 10 || AngleBetween(needle_dir, inward) > 0.1) {
          Enter(&s, Phase::kAlign);
        }
        break;
      }
      default:
        break;
    }
    if (Norm(Sub(e.object_pos(1), ee.pos)) > 0.03) Enter(&s, Phase::kApproach);
  }
  ArmAction(arm, step, want, grip, action + kCapsuleArmActionDim);
}

void BimanualInsertionExpert::Act(const TaskEnv& env, float* action) {
  const auto& e = static_cast<const BimanualInsertionEnv&>(env);
  for (ArmState& s : arm_) ++s.steps;
  ActSyringeArm(e, action);
  ActNeedleArm(e, action);
}

}  // namespace

std::unique_ptr<Expert> NewBimanualInsertionExpert(const BimanualInsertionTask* task) {
  return std::make_unique<BimanualInsertionExpert>(task);
}

}  // namespace dehp::actor::bimanual_insertion_internal
