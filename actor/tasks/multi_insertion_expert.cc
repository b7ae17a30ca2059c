// multi_insertion's scripted expert: pick each peg, carry it upright over its
// hole, align, push it in, release, in order 1, 2, 3 (multi_insertion.h).
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "actor/task.h"
#include "actor/tasks/capsule_arm.h"
#include "actor/tasks/multi_insertion_internal.h"
#include "common/rng.h"
#include "mujoco/mujoco.h"

namespace dehp::actor::multi_insertion_internal {
namespace {

class MultiInsertionExpert : public Expert {
 public:
  explicit MultiInsertionExpert(const MultiInsertionTask* task) : task_(task) {}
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
    kRelease,
    kRetreat,
    kIdle
  };
  // Waypoint randomisation, drawn for every peg at Reset.
  struct Plan {
    double travel_z;     // grasp-site height while moving, m
    double grasp_below;  // grasp site below the peg top, m
    double hover;        // peg bottom above the fixture top before inserting, m
    int close_steps, release_steps;
  };
  void Enter(Phase p) {
    phase_ = p;
    steps_in_phase_ = 0;
  }

  const MultiInsertionTask* task_;
  std::array<Plan, kNumPegs> plan_{};
  Phase phase_ = Phase::kApproach;
  int peg_ = 0;
  int steps_in_phase_ = 0;
  double yaw_ = 0.0;  // hand yaw held through the grasp
  Vec3 insert_xy_{};  // controller target xy when the insertion started
};

void MultiInsertionExpert::Reset(const TaskEnv& env, Rng* rng) {
  for (Plan& p : plan_) {
    p.travel_z = 0.15 + 0.03 * rng->Uniform();
    p.grasp_below = 0.017 + 0.006 * rng->Uniform();
    p.hover = 0.006 + 0.004 * rng->Uniform();
    p.close_steps = 5 + static_cast<int>(rng->UniformInt(3));
    p.release_steps = 4 + static_cast<int>(rng->UniformInt(3));
  }
  peg_ = env.StagesDone();
  Enter(peg_ < kNumPegs ? Phase::kApproach : Phase::kIdle);
}

void MultiInsertionExpert::Act(const TaskEnv& env, float* action) {
  const auto& e = static_cast<const MultiInsertionEnv&>(env);
  const EeState& ee = e.ee();
  const Vec3& tgt = e.target_pos();
  ++steps_in_phase_;
  if (peg_ < e.StagesDone()) {
    // The current peg counted (possibly while still pushing): let go.
    if (phase_ == Phase::kInsert || phase_ == Phase::kAlign) Enter(Phase::kRelease);
  }
  const int k = std::min(peg_, kNumPegs - 1);
  const Vec3 peg = e.peg_pos(k), bottom = e.peg_bottom(k);
  const auto& hole = e.hole(k);
  const Plan& plan = plan_[k];
  const double travel_z = plan.travel_z;
  const double peg_top = bottom[2] + 2 * kPegHalfHeight;
  // Hand yaw from its y axis (the finger direction), see DownQuat.
  const double hand_yaw = std::atan2(-ee.mat[1], ee.mat[4]);

  Vec3 goal = ee.pos;  // grasp-site goal
  // Hand orientation goal: straight down at the grasp yaw unless a phase
  // steers the held peg upright.
  Quat want = DownQuat(yaw_);
  const Quat upright = UprightingHandQuat(e.peg_quat(k), ee.quat, 0.0);
  double grip = -1.0;
  bool integrate_xy = false;  // goal xy is a correction added to the target
  Vec3 correction{};
  switch (phase_) {
    case Phase::kApproach: {
      yaw_ = WrapQuarter(e.peg_yaw(k));
      want = DownQuat(yaw_);
      goal = {peg[0], peg[1], travel_z};
      // Only come down once over the peg (cuts the corner high above it).
      const double dxy = std::hypot(ee.pos[0] - peg[0], ee.pos[1] - peg[1]);
      if (dxy < 0.03) goal[2] = std::max(peg_top + 0.03, ee.pos[2] - 0.01);
      if (dxy < 0.004 && std::abs(WrapQuarter(hand_yaw - yaw_)) < 0.05) Enter(Phase::kDescend);
      break;
    }
    case Phase::kDescend: {
      yaw_ = WrapQuarter(e.peg_yaw(k));
      want = DownQuat(yaw_);
      const double grasp_z = peg_top - plan.grasp_below;
      const double dxy = std::hypot(ee.pos[0] - peg[0], ee.pos[1] - peg[1]);
      goal = {peg[0], peg[1], dxy < 0.003 ? grasp_z : ee.pos[2]};
      if (std::abs(ee.pos[2] - grasp_z) < 0.003 && dxy < 0.003) Enter(Phase::kClose);
      break;
    }
    case Phase::kClose:
      grip = 1.0;
      goal = tgt;
      if (steps_in_phase_ >= plan.close_steps) Enter(Phase::kLift);
      break;
    case Phase::kLift: {
      grip = 1.0;
      goal = {tgt[0], tgt[1], travel_z};
      if (ee.pos[2] > travel_z - 0.01) {
        const double open = e.finger_opening();
        const bool held =
            open > 2 * kPegHalf - 0.003 && open < 2 * kPegHalf + 0.004 && bottom[2] > 0.03;
        Enter(held ? Phase::kTransport : Phase::kApproach);
      }
      break;
    }
    case Phase::kTransport: {
      grip = 1.0;
      // Carry the peg bottom over the hole, turning the peg square to it.
      want = upright;
      goal = {hole[0] + ee.pos[0] - bottom[0], hole[1] + ee.pos[1] - bottom[1], travel_z};
      const double err = std::hypot(hole[0] - bottom[0], hole[1] - bottom[1]);
      if (ee.pos[2] - bottom[2] > 0.09) {
        Enter(Phase::kApproach);  // dropped it
      } else if (err < 0.005) {
        Enter(Phase::kAlign);
      }
      break;
    }
    case Phase::kAlign: {
      grip = 1.0;
      want = upright;
      integrate_xy = true;
      correction = {0.5 * (hole[0] - bottom[0]), 0.5 * (hole[1] - bottom[1]), 0};
      goal[2] = ee.pos[2] + (kFixtureHeight + plan.hover - bottom[2]);
      const double err = std::hypot(hole[0] - bottom[0], hole[1] - bottom[1]);
      const double speed = std::hypot(ee.linvel[0], ee.linvel[1]);
      // The tolerance grows with time so that action noise cannot stall it,
      // up to half the clearance (the per-side gap).
      const double clearance = task_->hole_width(k) - 2 * kPegHalf;
      const double tol =
          std::min(0.0004 + 0.00002 * steps_in_phase_, std::max(0.0004, 0.5 * clearance));
      if (ee.pos[2] - bottom[2] > 0.09) {
        Enter(Phase::kApproach);
      } else if (err < tol && std::abs(bottom[2] - kFixtureHeight - plan.hover) < 0.003 &&
                 speed < 0.02) {
        insert_xy_ = tgt;
        Enter(Phase::kInsert);
      }
      break;
    }
    case Phase::kInsert: {
      grip = 1.0;
      want = upright;
      // A gentle push (about Λ_z · Kp · 8 mm) that the grasp can transmit
      // without the peg turning in the fingers.
      goal = {insert_xy_[0], insert_xy_[1], ee.pos[2] - 0.008};
      // Jammed or tipped in the fingers: back out and align again.
      mjtNum r[9];
      mju_quat2Mat(r, e.peg_quat(k).data());
      if (steps_in_phase_ > 30 || r[8] < std::cos(0.1)) Enter(Phase::kAlign);
      break;
    }
    case Phase::kRelease:
      grip = -1.0;
      want = DownQuat(hand_yaw);
      goal = tgt;
      if (steps_in_phase_ >= plan.release_steps) Enter(Phase::kRetreat);
      break;
    case Phase::kRetreat:
      want = DownQuat(hand_yaw);
      goal = {tgt[0], tgt[1], travel_z};
      if (ee.pos[2] > travel_z - 0.015) {
        peg_ = e.StagesDone();
        if (peg_ >= kNumPegs) {
          Enter(Phase::kIdle);
        } else {
          Enter(Phase::kApproach);
        }
      }
      break;
    case Phase::kIdle:
      goal = tgt;
      break;
  }

  for (int i = 0; i < 3; ++i) {
    const double step = integrate_xy && i < 2 ? correction[i] : goal[i] - tgt[i];
    action[i] = static_cast<float>(std::clamp(step / task_->max_step(), -1.0, 1.0));
  }
  const Vec3 rot = RotationError(want, e.target_quat());
  for (int i = 0; i < 3; ++i) {
    action[3 + i] = static_cast<float>(std::clamp(rot[i] / task_->max_rot(), -1.0, 1.0));
  }
  action[6] = static_cast<float>(grip);
}
}  // namespace

std::unique_ptr<Expert> NewMultiInsertionExpert(const MultiInsertionTask* task) {
  return std::make_unique<MultiInsertionExpert>(task);
}

}  // namespace dehp::actor::multi_insertion_internal
