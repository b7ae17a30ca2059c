// leg_assembly's scripted expert (leg_assembly.h describes its phases).
#include <algorithm>
#include <cmath>
#include <memory>

#include "actor/tasks/capsule_arm.h"
#include "actor/tasks/leg_assembly_internal.h"
#include "common/rng.h"

namespace dehp::actor::leg_assembly_internal {
namespace {

// ---------------------------------------------------------------------------
// Expert.

// The normalised action that moves the target by `step` and turns it toward
// `want`: the rotation (at most max_rot) written in the 6-D form Control reads.
void ExpertAction(const CapsuleArmController& arm, const Vec3& step, const Quat& want, double grip,
                  float* action) {
  const CapsuleArmLimits& l = arm.limits();
  for (int i = 0; i < 3; ++i) {
    action[i] = static_cast<float>(std::clamp(step[i] / l.max_step, -1.0, 1.0));
  }
  Vec3 rot = RotationError(want, arm.target_quat());
  const double angle = std::sqrt(rot[0] * rot[0] + rot[1] * rot[1] + rot[2] * rot[2]);
  mjtNum q[4] = {1, 0, 0, 0}, r[9];
  if (angle > 1e-12) {
    const double a = std::min(angle, l.max_rot);
    const mjtNum axis[3] = {rot[0] / angle, rot[1] / angle, rot[2] / angle};
    mju_axisAngle2Quat(q, axis, a);
  }
  mju_quat2Mat(r, q);
  for (int i = 0; i < 3; ++i) {
    action[3 + i] =
        static_cast<float>(std::clamp((r[3 * i] - (i == 0 ? 1.0 : 0.0)) / l.max_rot, -1.0, 1.0));
    action[6 + i] = static_cast<float>(
        std::clamp((r[3 * i + 1] - (i == 1 ? 1.0 : 0.0)) / l.max_rot, -1.0, 1.0));
  }
  action[9] = static_cast<float>(grip);
}

class LegAssemblyExpert : public Expert {
 public:
  explicit LegAssemblyExpert(const LegAssemblyTask* task) : task_(task) {}
  void Reset(const TaskEnv& env, Rng* rng) override;
  void Act(const TaskEnv& env, float* action) override;

 private:
  enum class Phase {
    kApproach,
    kDescend,
    kClose,
    kLift,
    kTransport,
    kAlign,
    kInsert,
    kTurn,
    kOpen,
    kTurnBack,
    kRegrip,
    kRelease,
    kRetreat,
    kIdle
  };
  void Enter(Phase p) {
    phase_ = p;
    steps_ = 0;
  }

  const LegAssemblyTask* task_;
  Phase phase_ = Phase::kApproach;
  int steps_ = 0;
  // Waypoint randomisation, drawn at Reset.
  double travel_z_ = 0, grasp_below_ = 0, hover_ = 0;
  int close_steps_ = 0, open_steps_ = 0;
  double yaw_ = 0;         // hand yaw held through the grasp
  double stroke_yaw_ = 0;  // hand yaw at the start of the current stroke
};

void LegAssemblyExpert::Reset(const TaskEnv& env, Rng* rng) {
  travel_z_ = 0.18 + 0.03 * rng->Uniform();
  grasp_below_ = 0.015 + 0.008 * rng->Uniform();
  hover_ = 0.006 + 0.004 * rng->Uniform();
  close_steps_ = 5 + static_cast<int>(rng->UniformInt(3));
  open_steps_ = 4 + static_cast<int>(rng->UniformInt(3));
  const int done = env.StagesDone();
  Enter(done == 0   ? Phase::kApproach
        : done == 1 ? Phase::kTransport
        : done == 2 ? Phase::kRegrip
                    : Phase::kIdle);
  const auto& e = static_cast<const LegAssemblyEnv&>(env);
  const EeState& ee = e.arm().ee();
  yaw_ = stroke_yaw_ = std::atan2(-ee.mat[1], ee.mat[4]);
}

void LegAssemblyExpert::Act(const TaskEnv& env, float* action) {
  const auto& e = static_cast<const LegAssemblyEnv&>(env);
  const CapsuleArmController& arm = e.arm();
  const EeState& ee = arm.ee();
  const Vec3& tgt = arm.target_pos();
  ++steps_;
  if (e.StagesDone() >= kNumStages && phase_ != Phase::kRetreat && phase_ != Phase::kIdle &&
      phase_ != Phase::kRelease) {
    Enter(Phase::kRelease);
  }
  const Vec3 leg = e.leg_pos(), bottom = e.leg_bottom(), hole = e.insert_pos();
  const double leg_top = leg[2] + kLegHalfLen * e.leg_axis()[2];
  const double hand_yaw = std::atan2(-ee.mat[1], ee.mat[4]);
  mjtNum lr[9];
  mju_quat2Mat(lr, e.leg_quat().data());
  const double leg_yaw = YawOf(lr);

  Vec3 goal = ee.pos;
  Quat want = DownQuat(yaw_);
  double grip = -1.0;
  bool integrate_xy = false;
  Vec3 correction{};
  const double top_z = kTopHeight;  // the tabletop stands on the table
  switch (phase_) {
    case Phase::kApproach: {
      yaw_ = hand_yaw + WrapQuarter(leg_yaw - hand_yaw);
      want = DownQuat(yaw_);
      goal = {leg[0], leg[1], travel_z_};
      const double dxy = std::hypot(ee.pos[0] - leg[0], ee.pos[1] - leg[1]);
      if (dxy < 0.03) goal[2] = std::max(leg_top + 0.03, ee.pos[2] - 0.01);
      if (dxy < 0.004 && std::abs(WrapPi(hand_yaw - yaw_)) < 0.05) Enter(Phase::kDescend);
      break;
    }
    case Phase::kDescend: {
      yaw_ = hand_yaw + WrapQuarter(leg_yaw - hand_yaw);
      want = DownQuat(yaw_);
      const double grasp_z = leg_top - grasp_below_;
      const double dxy = std::hypot(ee.pos[0] - leg[0], ee.pos[1] - leg[1]);
      goal = {leg[0], leg[1], dxy < 0.003 ? grasp_z : ee.pos[2]};
      if (std::abs(ee.pos[2] - grasp_z) < 0.003 && dxy < 0.003) Enter(Phase::kClose);
      break;
    }
    case Phase::kClose:
      grip = 1.0;
      goal = tgt;
      if (steps_ >= close_steps_) Enter(Phase::kLift);
      break;
    case Phase::kLift: {
      grip = 1.0;
      goal = {tgt[0], tgt[1], travel_z_};
      if (ee.pos[2] > travel_z_ - 0.01) {
        const double open = arm.FingerOpening(e.data());
        const bool held =
            open > 2 * kLegHalf - 0.003 && open < 2 * kLegHalf + 0.004 && bottom[2] > top_z + 0.02;
        Enter(held ? Phase::kTransport : Phase::kApproach);
      }
      break;
    }
    case Phase::kTransport: {
      grip = 1.0;
      want = UprightingHandQuat(e.leg_quat(), ee.quat, e.insert_yaw());
      goal = {hole[0] + ee.pos[0] - bottom[0], hole[1] + ee.pos[1] - bottom[1], travel_z_};
      const double err = std::hypot(hole[0] - bottom[0], hole[1] - bottom[1]);
      if (ee.pos[2] - bottom[2] > 0.12 || bottom[2] < top_z - 0.005) {
        Enter(Phase::kApproach);  // dropped it
      } else if (err < 0.005) {
        Enter(Phase::kAlign);
      }
      break;
    }
    case Phase::kAlign: {
      grip = 1.0;
      want = UprightingHandQuat(e.leg_quat(), ee.quat, e.insert_yaw());
      integrate_xy = true;
      correction = {0.5 * (hole[0] - bottom[0]), 0.5 * (hole[1] - bottom[1]), 0};
      goal[2] = ee.pos[2] + (top_z + hover_ - bottom[2]);
      const double err = std::hypot(hole[0] - bottom[0], hole[1] - bottom[1]);
      const double yaw_err = std::abs(WrapQuarter(leg_yaw - e.insert_yaw()));
      const double speed = std::hypot(ee.linvel[0], ee.linvel[1]);
      const double clearance = task_->key_width() - 2 * kLegHalf;
      const double tol = std::min(0.0004 + 0.00002 * steps_, std::max(0.0004, 0.5 * clearance));
      if (ee.pos[2] - bottom[2] > 0.12) {
        Enter(Phase::kApproach);
      } else if (err < tol && yaw_err < 0.02 + 0.0005 * steps_ &&
                 std::abs(bottom[2] - top_z - hover_) < 0.003 && speed < 0.02) {
        Enter(Phase::kInsert);
      }
      break;
    }
    case Phase::kInsert: {
      grip = 1.0;
      want = UprightingHandQuat(e.leg_quat(), ee.quat, e.insert_yaw());
      // Follow the axis as the leg goes down the bore (the bore guides it).
      integrate_xy = true;
      correction = {0.3 * (hole[0] - bottom[0]), 0.3 * (hole[1] - bottom[1]), 0};
      goal[2] = ee.pos[2] - 0.008;
      if (e.StagesDone() >= 2) {
        stroke_yaw_ = hand_yaw;
        Enter(Phase::kTurn);
      } else if (steps_ > 60 || e.leg_axis()[2] < std::cos(0.12)) {
        Enter(Phase::kAlign);  // jammed or tipped in the fingers: back out
      }
      break;
    }
    case Phase::kTurn: {
      // A quarter turn clockwise (decreasing yaw), pushing lightly down.
      grip = 1.0;
      // The target leads the hand (by up to the controller's 0.3 rad), so
      // steer it from its own yaw, not the hand's.
      const double turned = WrapPi(stroke_yaw_ - hand_yaw);
      mjtNum tr[9];
      mju_quat2Mat(tr, arm.target_quat().data());
      const double target_yaw = std::atan2(-tr[1], tr[4]);
      const double left = std::max(0.0, M_PI_2 - WrapPi(stroke_yaw_ - target_yaw));
      want = DownQuat(target_yaw - std::min(task_->limits().max_rot, left));
      goal = {tgt[0], tgt[1], ee.pos[2] - 0.004};
      if (turned > M_PI_2 - 0.03 || steps_ > 80) Enter(Phase::kOpen);
      break;
    }
    case Phase::kOpen:
      grip = -1.0;
      want = DownQuat(hand_yaw);
      goal = tgt;
      if (steps_ >= open_steps_) Enter(Phase::kTurnBack);
      break;
    case Phase::kTurnBack: {
      // Back to the leg's faces nearest the first stroke's yaw.
      grip = -1.0;
      const double back = stroke_yaw_ + WrapQuarter(leg_yaw - stroke_yaw_);
      want = DownQuat(back);
      goal = {tgt[0] + 0.5 * (leg[0] - ee.pos[0]), tgt[1] + 0.5 * (leg[1] - ee.pos[1]),
              std::max(ee.pos[2], leg_top - grasp_below_)};
      if (std::abs(WrapPi(hand_yaw - back)) < 0.05 || steps_ > 80) Enter(Phase::kRegrip);
      break;
    }
    case Phase::kRegrip:
      grip = 1.0;
      want = DownQuat(hand_yaw);
      goal = tgt;
      if (steps_ >= close_steps_) {
        stroke_yaw_ = hand_yaw;
        Enter(Phase::kTurn);
      }
      break;
    case Phase::kRelease:
      grip = -1.0;
      want = DownQuat(hand_yaw);
      goal = tgt;
      if (steps_ >= open_steps_) Enter(Phase::kRetreat);
      break;
    case Phase::kRetreat:
      want = DownQuat(hand_yaw);
      goal = {tgt[0], tgt[1], travel_z_};
      if (ee.pos[2] > travel_z_ - 0.015) Enter(Phase::kIdle);
      break;
    case Phase::kIdle:
      goal = tgt;
      break;
  }
  Vec3 step;
  for (int i = 0; i < 3; ++i) step[i] = integrate_xy && i < 2 ? correction[i] : goal[i] - tgt[i];
  ExpertAction(arm, step, want, grip, action);
}

}  // namespace

std::unique_ptr<Expert> NewLegAssemblyExpert(const LegAssemblyTask* task) {
  return std::make_unique<LegAssemblyExpert>(task);
}

}  // namespace dehp::actor::leg_assembly_internal
