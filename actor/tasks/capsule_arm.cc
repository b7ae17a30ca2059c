#include "actor/tasks/capsule_arm.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <initializer_list>

#include "absl/strings/str_format.h"
#include "actor/mujoco_util.h"
#include "actor/tasks/capsule_arm_osc.h"
#include "common/log.h"

namespace dehp::actor {
namespace {

constexpr double kFingerRange = 0.030;  // each finger's inner face from the centre, m

using capsule_arm_osc::kHome;
using capsule_arm_osc::kTorqueLimit;

// The target's lead on the hand; see the header for the force bound it gives.
constexpr double kLeadPos = 0.02;
constexpr double kLeadRot = 0.3;

}  // namespace

void AppendCapsuleArmBodies(const CapsuleArmSpec& s, std::string* x) {
  const char* p = s.prefix.c_str();
  const int ct = s.contype, ca = s.conaffinity;
  if (s.base_body) {
    absl::StrAppendFormat(x, "    <body name=\"%sbase\" pos=\"%g %g 0\" quat=\"%g 0 0 %g\">\n", p,
                          s.base_x, s.base_y, std::cos(s.base_yaw / 2), std::sin(s.base_yaw / 2));
  } else {
    if (s.base_x != 0.0 || s.base_y != 0.0 || s.base_yaw != 0.0) {
      Log(LogLevel::kWarning, "dehp: an arm without a base body must stand at the origin\n");
      std::abort();  // a programming error in the task
    }
  }
  absl::StrAppendFormat(
      x,
      R"(      <geom type="cylinder" contype="0" conaffinity="0" pos="0 0 0.05" size="0.07 0.05"/>
      <body name="%slink1" pos="0 0 0.1">
        <joint name="%sj1" axis="0 0 1" range="-2.9 2.9" armature="0.05" damping="0.5"/>
        <geom contype="0" conaffinity="0" type="capsule" fromto="0 0 0 0 0 0.25" size="0.06" mass="3"/>
        <body name="%slink2" pos="0 0 0.25">
          <joint name="%sj2" axis="0 1 0" range="-1.8 1.8" armature="0.05" damping="0.5"/>
          <geom contype="%d" conaffinity="%d" type="capsule" fromto="0 0 0 0 0 0.2" size="0.05" mass="2"/>
          <body name="%slink3" pos="0 0 0.2">
            <joint name="%sj3" axis="0 0 1" range="-2.9 2.9" armature="0.05" damping="0.5"/>
            <geom contype="%d" conaffinity="%d" type="capsule" fromto="0 0 0 0 0 0.2" size="0.05" mass="2"/>
            <body name="%slink4" pos="0 0 0.2">
              <joint name="%sj4" axis="0 1 0" range="0.05 2.9" armature="0.05" damping="0.5"/>
              <geom contype="%d" conaffinity="%d" type="capsule" fromto="0 0 0 0 0 0.2" size="0.045" mass="1.5"/>
              <body name="%slink5" pos="0 0 0.2">
                <joint name="%sj5" axis="0 0 1" range="-2.9 2.9" armature="0.05" damping="0.5"/>
                <geom contype="%d" conaffinity="%d" type="capsule" fromto="0 0 0 0 0 0.2" size="0.04" mass="1.5"/>
                <body name="%slink6" pos="0 0 0.2">
                  <joint name="%sj6" axis="0 1 0" range="-1.0 3.0" armature="0.05" damping="0.5"/>
                  <geom contype="%d" conaffinity="%d" type="capsule" fromto="0 0 0 0 0 0.06" size="0.035" mass="0.8"/>
                  <body name="%shand" pos="0 0 0.08">
                    <joint name="%sj7" axis="0 0 1" range="-2.9 2.9" armature="0.05" damping="0.5"/>
                    <geom contype="%d" conaffinity="%d" type="box" pos="0 0 0.03" size="0.02 0.045 0.01" mass="0.4"/>
                    <site name="%sgrip" pos="0 0 0.075"/>
)",
      p, p, p, p, ct, ca, p, p, ct, ca, p, p, ct, ca, p, p, ct, ca, p, p, ct, ca, p, p, ct, ca, p);
  for (const auto& [side, sign] : {std::pair<const char*, int>{"l", 1}, {"r", -1}}) {
    absl::StrAppendFormat(x, R"(                    <body name="%sfinger_%s" pos="0 0 0.04">
                      <joint name="%sfinger_%s" type="slide" axis="0 %d 0" range="0 %g" damping="15"/>
                      <geom contype="%d" conaffinity="%d" type="box" pos="0 %g 0.025" size="0.012 0.005 0.025"
                            mass="0.05" condim="4" friction="1.5 0.01 0.0001"/>
                    </body>
)",
                          p, side, p, side, sign, kFingerRange, ct, ca, sign * 0.005);
  }
  *x += R"(                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
)";
  if (s.base_body) *x += "    </body>\n";
}

void AppendCapsuleArmActuators(const CapsuleArmSpec& s, std::string* x) {
  for (int j = 0; j < kCapsuleArmJoints; ++j) {
    absl::StrAppendFormat(x,
                          "    <motor name=\"%sj%d\" joint=\"%sj%d\" ctrllimited=\"true\" "
                          "ctrlrange=\"%g %g\"/>\n",
                          s.prefix, j + 1, s.prefix, j + 1, -kTorqueLimit[j], kTorqueLimit[j]);
  }
  // Finger servos: about 20 N of squeeze on a 24 mm object, capped at 40 N.
  for (const char* f : {"finger_l", "finger_r"}) {
    absl::StrAppendFormat(x,
                          "    <position joint=\"%s%s\" kp=\"2000\" ctrllimited=\"true\" "
                          "ctrlrange=\"0 %g\" forcelimited=\"true\" forcerange=\"-40 40\"/>\n",
                          s.prefix, f, kFingerRange);
  }
}

CapsuleArmIds FindCapsuleArm(const mjModel* m, const std::string& prefix) {
  CapsuleArmIds ids;
  ids.site = RequireId(m, mjOBJ_SITE, (prefix + "grip").c_str());
  const int j1 = RequireId(m, mjOBJ_JOINT, (prefix + "j1").c_str());
  ids.dof = m->jnt_dofadr[j1];
  ids.ctrl = RequireId(m, mjOBJ_ACTUATOR, (prefix + "j1").c_str());
  return ids;
}

CapsuleArmController::CapsuleArmController(const mjModel* m, const CapsuleArmIds& ids,
                                           const CapsuleArmLimits& limits)
    : m_(m), ids_(ids), limits_(limits), jac_(6 * m->nv), jminv_(6 * m->nv) {}

void CapsuleArmController::SetHomePosture(const double* u, mjData* d) const {
  for (int j = 0; j < kCapsuleArmJoints; ++j) d->qpos[ids_.dof + j] = kHome[j] + 0.1 * (u[j] - 0.5);
  for (int i = 0; i < 2; ++i) {
    d->qpos[ids_.dof + kCapsuleArmJoints + i] = kCapsuleArmFingerOpen;
    d->ctrl[ids_.ctrl + kCapsuleArmJoints + i] = kCapsuleArmFingerOpen;
  }
}

void CapsuleArmController::Hold(const mjData* d) {
  Refresh(d);
  target_pos_ = ee_.pos;
  target_quat_ = ee_.quat;
}

void CapsuleArmController::Refresh(const mjData* d) {
  const int nv = m_->nv, s = ids_.site;
  for (int i = 0; i < 3; ++i) ee_.pos[i] = d->site_xpos[3 * s + i];
  for (int i = 0; i < 9; ++i) ee_.mat[i] = d->site_xmat[9 * s + i];
  mju_mat2Quat(ee_.quat.data(), ee_.mat);
  mj_jacSite(m_, d, jac_.data(), jac_.data() + 3 * nv, s);
  for (int i = 0; i < 3; ++i) {
    double v = 0, w = 0;
    for (int j = ids_.dof; j < ids_.dof + kCapsuleArmDofs; ++j) {
      v += jac_[i * nv + j] * d->qvel[j];
      w += jac_[(3 + i) * nv + j] * d->qvel[j];
    }
    ee_.linvel[i] = v;
    ee_.angvel[i] = w;
  }
}

double CapsuleArmController::FingerOpening(const mjData* d) const {
  return d->qpos[ids_.dof + kCapsuleArmJoints] + d->qpos[ids_.dof + kCapsuleArmJoints + 1];
}

void AppendCapsuleArmObsKeys(const std::string& robot,
                             std::vector<std::pair<std::string, int>>* keys) {
  for (const auto& [name, size] :
       std::initializer_list<std::pair<const char*, int>>{{"eef_pos", 3},
                                                          {"eef_rot6d", 6},
                                                          {"eef_linvel", 3},
                                                          {"eef_angvel", 3},
                                                          {"gripper_opening", 1},
                                                          {"target_pos_error", 3},
                                                          {"target_rot_error", 3}}) {
    keys->emplace_back(robot + "_" + name, size);
  }
}

void CapsuleArmController::Observe(const mjData* d, float* obs) const {
  int o = 0;
  auto put = [&](double v) { obs[o++] = static_cast<float>(v); };
  for (int i = 0; i < 3; ++i) put(ee_.pos[i]);
  for (int c = 0; c < 2; ++c) {
    for (int r = 0; r < 3; ++r) put(ee_.mat[3 * r + c]);
  }
  for (int i = 0; i < 3; ++i) put(ee_.linvel[i]);
  for (int i = 0; i < 3; ++i) put(ee_.angvel[i]);
  put(FingerOpening(d));
  for (int i = 0; i < 3; ++i) put(target_pos_[i] - ee_.pos[i]);
  const Vec3 rot = RotationError(target_quat_, ee_.quat);
  for (int i = 0; i < 3; ++i) put(rot[i]);
}

void CapsuleArmController::Command(const float* action, mjData* d) {
  // Move the target pose, then keep it within a lead of the hand so that a
  // blocked hand never winds up an unbounded force.
  for (int i = 0; i < 3; ++i) {
    double t = target_pos_[i] + action[i] * limits_.max_step;
    t = std::clamp(t, ee_.pos[i] - kLeadPos, ee_.pos[i] + kLeadPos);
    target_pos_[i] = std::clamp(t, limits_.target_lo[i], limits_.target_hi[i]);
  }
  const mjtNum omega[3] = {action[3] * limits_.max_rot, action[4] * limits_.max_rot,
                           action[5] * limits_.max_rot};
  const mjtNum angle = mju_norm3(omega);
  if (angle > 0) {
    mjtNum axis[3] = {omega[0] / angle, omega[1] / angle, omega[2] / angle}, dq[4], q[4];
    mju_axisAngle2Quat(dq, axis, angle);
    mju_mulQuat(q, dq, target_quat_.data());
    mju_normalize4(q);
    target_quat_ = {q[0], q[1], q[2], q[3]};
  }
  const Vec3 lead = RotationError(target_quat_, ee_.quat);
  const double lead_angle = std::sqrt(lead[0] * lead[0] + lead[1] * lead[1] + lead[2] * lead[2]);
  if (lead_angle > kLeadRot) {
    // Pull the target back onto the cone of half-angle kLeadRot around the hand.
    mjtNum axis[3] = {lead[0] / lead_angle, lead[1] / lead_angle, lead[2] / lead_angle}, dq[4],
           q[4];
    mju_axisAngle2Quat(dq, axis, kLeadRot);
    mju_mulQuat(q, dq, ee_.quat.data());
    target_quat_ = {q[0], q[1], q[2], q[3]};
  }
  const double grip = std::clamp(static_cast<double>(action[6]), -1.0, 1.0);
  d->ctrl[ids_.ctrl + kCapsuleArmJoints] = d->ctrl[ids_.ctrl + kCapsuleArmJoints + 1] =
      kCapsuleArmFingerOpen * (1.0 - grip) / 2;
}

Quat DownQuat(double psi) { return {0.0, -std::sin(psi / 2), std::cos(psi / 2), 0.0}; }

Vec3 RotationError(const Quat& to, const Quat& from) {
  mjtNum inv[4], err[4], v[3];
  mju_negQuat(inv, from.data());
  mju_mulQuat(err, to.data(), inv);
  mju_quat2Vel(v, err, 1.0);
  return {v[0], v[1], v[2]};
}

Quat AxisAligningHandQuat(const Vec3& axis, const Vec3& goal, const Quat& hand) {
  // the smallest rotation taking axis onto goal
  mjtNum cross[3], tilt[4] = {1, 0, 0, 0};
  mju_cross(cross, axis.data(), goal.data());
  const double s = mju_norm3(cross);
  if (s > 1e-9) {
    const mjtNum unit[3] = {cross[0] / s, cross[1] / s, cross[2] / s};
    mju_axisAngle2Quat(tilt, unit, std::atan2(s, mju_dot3(axis.data(), goal.data())));
  }
  mjtNum q[4], r[9];
  mju_mulQuat(q, tilt, hand.data());
  // then the roll about goal that brings the hand's z axis nearest to down,
  // both projected on the plane normal to goal
  mju_quat2Mat(r, q);
  const mjtNum z[3] = {r[2], r[5], r[8]}, down[3] = {0, 0, -1};
  mjtNum zp[3], dp[3], zxd[3];
  mju_addScl3(zp, z, goal.data(), -mju_dot3(z, goal.data()));
  mju_addScl3(dp, down, goal.data(), -mju_dot3(down, goal.data()));
  mju_cross(zxd, zp, dp);
  const double roll = std::atan2(mju_dot3(zxd, goal.data()), mju_dot3(zp, dp));
  mjtNum rq[4], out[4];
  mju_axisAngle2Quat(rq, goal.data(), roll);
  mju_mulQuat(out, rq, q);
  return {out[0], out[1], out[2], out[3]};
}

double WrapQuarter(double a) { return a - M_PI_2 * std::round(a / M_PI_2); }

Quat UprightingHandQuat(const Quat& obj_quat, const Quat& hand_quat, double face_yaw) {
  mjtNum r[9];
  mju_quat2Mat(r, obj_quat.data());
  const double u[3] = {r[2], r[5], r[8]};  // peg axis in the world
  mjtNum tilt[4] = {1, 0, 0, 0};
  const double s = std::hypot(u[0], u[1]);  // |u x z|
  if (s > 1e-9) {
    const mjtNum axis[3] = {u[1] / s, -u[0] / s, 0.0};
    mju_axisAngle2Quat(tilt, axis, std::atan2(s, u[2]));
  }
  mjtNum upright[4], rr[9];
  mju_mulQuat(upright, tilt, obj_quat.data());
  mju_quat2Mat(rr, upright);
  const mjtNum z[3] = {0, 0, 1};
  mjtNum yaw[4], fix[4], out[4];
  mju_axisAngle2Quat(yaw, z, WrapQuarter(face_yaw - std::atan2(rr[3], rr[0])));
  mju_mulQuat(fix, yaw, tilt);
  mju_mulQuat(out, fix, hand_quat.data());
  return {out[0], out[1], out[2], out[3]};
}

double AngleBetween(const Vec3& a, const Vec3& b) {
  mjtNum c[3];
  mju_cross(c, a.data(), b.data());
  return std::atan2(mju_norm3(c), mju_dot3(a.data(), b.data()));
}

void ArmAction(const CapsuleArmController& arm, const Vec3& step, const Quat& want, double grip,
               float* action) {
  const CapsuleArmLimits& l = arm.limits();
  for (int i = 0; i < 3; ++i) {
    action[i] = static_cast<float>(std::clamp(step[i] / l.max_step, -1.0, 1.0));
  }
  const Vec3 rot = RotationError(want, arm.target_quat());
  for (int i = 0; i < 3; ++i) {
    action[3 + i] = static_cast<float>(std::clamp(rot[i] / l.max_rot, -1.0, 1.0));
  }
  action[6] = static_cast<float>(grip);
}

}  // namespace dehp::actor
