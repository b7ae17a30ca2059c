// CapsuleArmController::ApplyTorques, the operational-space controller that
// runs at the physics rate, defined inline so that it is compiled into each
// task's physics loop. The published multi_insertion numbers were made with
// the controller inlined there; compiled out of line, the same formulas round
// a few torques differently in the last bit (the compiler fuses multiply-adds
// by context), and tests/actor/golden_trace_test.cc would fail. Include this
// header in every file that calls ApplyTorques.
#ifndef DEHP_ACTOR_TASKS_CAPSULE_ARM_OSC_H_
#define DEHP_ACTOR_TASKS_CAPSULE_ARM_OSC_H_

#include <Eigen/Dense>
#include <algorithm>

#include "actor/tasks/capsule_arm.h"
#include "mujoco/mujoco.h"

namespace dehp::actor {
namespace capsule_arm_osc {

// Home posture: hand pointing down (planar joints sum to pi). The null-space
// term pulls toward it.
inline constexpr double kHome[kCapsuleArmJoints] = {0.0, 0.6, 0.0, 1.9, 0.0, 0.6416, 0.0};
inline constexpr double kTorqueLimit[kCapsuleArmJoints] = {80, 80, 60, 60, 20, 20, 10};  // N m

// Task-space stiffness in 1/s², critical damping (Λ is about 4-5 kg in
// translation, so the stiffness is about 2000 N/m).
inline constexpr double kKpPos = 400.0, kKdPos = 40.0;
inline constexpr double kKpRot = 300.0, kKdRot = 35.0;
inline constexpr double kKpNull = 5.0, kKdNull = 1.0;  // N m / rad, N m s / rad
inline constexpr double kLambdaReg = 1e-3;             // added to J M⁻¹ Jᵀ before inverting

}  // namespace capsule_arm_osc

inline void CapsuleArmController::ApplyTorques(mjData* d) {
  using namespace capsule_arm_osc;  // NOLINT: the gains below
  const int nv = m_->nv, s = ids_.site, j0 = ids_.dof;
  // jac_ rows: 3 translational, then 3 rotational, nv columns each; only this
  // arm's columns j0 .. j0 + 8 are non-zero.
  mj_jacSite(m_, d, jac_.data(), jac_.data() + 3 * nv, s);
  // Rows of J M⁻¹ (M is symmetric, so solving M X = Jᵀ row by row).
  mj_solveM(m_, d, jminv_.data(), jac_.data(), 6);

  Eigen::Matrix<double, 6, 6> lambda_inv;
  Eigen::Matrix<double, 6, kCapsuleArmJoints> J, JMinv;
  for (int r = 0; r < 6; ++r) {
    for (int j = 0; j < kCapsuleArmJoints; ++j) {
      J(r, j) = jac_[r * nv + j0 + j];
      JMinv(r, j) = jminv_[r * nv + j0 + j];
    }
  }
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      double sum = 0;
      for (int j = j0; j < j0 + kCapsuleArmDofs; ++j) sum += jminv_[r * nv + j] * jac_[c * nv + j];
      lambda_inv(r, c) = sum;
    }
  }
  lambda_inv.diagonal().array() += kLambdaReg;
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> lambda_inv_ldlt(lambda_inv);

  Eigen::Matrix<double, kCapsuleArmJoints, 1> qd, q;
  for (int j = 0; j < kCapsuleArmJoints; ++j) {
    q(j) = d->qpos[j0 + j];
    qd(j) = d->qvel[j0 + j];
  }
  const Eigen::Matrix<double, 6, 1> v = J * qd;
  Quat cur;
  mju_mat2Quat(cur.data(), d->site_xmat + 9 * s);
  const Vec3 er = RotationError(target_quat_, cur);
  Eigen::Matrix<double, 6, 1> acc;
  for (int i = 0; i < 3; ++i) {
    acc(i) = kKpPos * (target_pos_[i] - d->site_xpos[3 * s + i]) - kKdPos * v(i);
    acc(3 + i) = kKpRot * er[i] - kKdRot * v(3 + i);
  }
  const Eigen::Matrix<double, 6, 1> force = lambda_inv_ldlt.solve(acc);
  Eigen::Matrix<double, kCapsuleArmJoints, 1> tau = J.transpose() * force;

  // Posture torque projected into the dynamically consistent null space:
  // τ0 - Jᵀ Λ J M⁻¹ τ0.
  Eigen::Matrix<double, kCapsuleArmJoints, 1> tau0;
  for (int j = 0; j < kCapsuleArmJoints; ++j) {
    tau0(j) = kKpNull * (kHome[j] - q(j)) - kKdNull * qd(j);
  }
  tau += tau0 - J.transpose() * lambda_inv_ldlt.solve(JMinv * tau0);

  for (int j = 0; j < kCapsuleArmJoints; ++j) {
    d->ctrl[ids_.ctrl + j] =
        std::clamp(tau(j) + d->qfrc_bias[j0 + j], -kTorqueLimit[j], kTorqueLimit[j]);
  }
}

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_TASKS_CAPSULE_ARM_OSC_H_
