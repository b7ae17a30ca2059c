#include "actor/tasks/multi_insertion.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/mujoco_util.h"
#include "actor/tasks/capsule_arm.h"
#include "actor/tasks/multi_insertion_internal.h"

namespace dehp::actor {
namespace multi_insertion_internal {
namespace {

constexpr int kHandTreeDofs = kArmDofs + 2;  // arm + two fingers: the only coupled dofs
constexpr int kObsDim = 49;
constexpr int kRelativeDim = 15;     // relative_features: 3 x 3 + 3 x 2
constexpr double kReachClip = 0.05;  // peg minus hand, per axis, m
constexpr double kAlignClip = 0.02;  // hole minus peg bottom, per axis, m
constexpr int kActionDim = 7;
constexpr double kTimestep = 0.002;
constexpr int kSubsteps = 20;  // 25 Hz control

// Geometry, metres (more in multi_insertion_internal.h).
constexpr double kPegMass = 0.05;
constexpr double kFixtureHalf = 0.035;
constexpr double kInsertDepth = 0.015;
constexpr double kFingerOpen = 0.025;  // servo target for gripper = -1
// Nominal layout in front of the arm; pegs and holes in reversed order so
// every transport crosses the workspace.
constexpr double kPegNominal[kNumPegs][2] = {{0.40, 0.15}, {0.40, 0.0}, {0.40, -0.15}};
constexpr double kHoleNominal[kNumPegs][2] = {{0.58, -0.15}, {0.58, 0.0}, {0.58, 0.15}};

// Home posture: hand pointing down above the middle of the workspace (planar
// joints sum to pi). The null-space term pulls toward it.
constexpr double kHome[kArmDofs] = {0.0, 0.6, 0.0, 1.9, 0.0, 0.6416, 0.0};
constexpr double kTorqueLimit[kArmDofs] = {80, 80, 60, 60, 20, 20, 10};  // N m

// Controller: task-space stiffness in 1/s², critical damping. Λ at the hand
// is about 4-5 kg in translation, so the stiffness is about 2000 N/m. The lead
// bounds how far the target may run ahead of the hand and so the force on a
// blocked hand: about 40 N at 2 cm (the expert pushes pegs in with 8 mm).
constexpr double kKpPos = 400.0, kKdPos = 40.0;
constexpr double kKpRot = 300.0, kKdRot = 35.0;
constexpr double kKpNull = 5.0, kKdNull = 1.0;  // N m / rad, N m s / rad
constexpr double kLambdaReg = 1e-3;             // added to J M⁻¹ Jᵀ before inverting
constexpr double kLeadPos = 0.02;
constexpr double kLeadRot = 0.3;
constexpr double kTargetLo[3] = {0.15, -0.40, 0.02};
constexpr double kTargetHi[3] = {0.80, 0.40, 0.45};

double HoleWidth(const v1::MultiInsertionConfig& c, int k) {
  const double clearance[kNumPegs] = {c.peg1_clearance_mm(), c.peg2_clearance_mm(),
                                      c.peg3_clearance_mm()};
  return 2 * kPegHalf + clearance[k] * c.clearance_scale() * 1e-3;
}

// An axis-aligned static box given by its extents, metres.
void AppendBox(double x0, double x1, double y0, double y1, double z0, double z1, std::string* x) {
  absl::StrAppendFormat(
      x, "      <geom class=\"static\" type=\"box\" pos=\"%g %g %g\" size=\"%g %g %g\"/>\n",
      (x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2, (x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2);
}

// A square hole of width w through a 2L x 2L block of height H, with a 45°
// chamfer of depth ch around its mouth. Primitives cannot be subtracted, so
// the block is built up: four full-height walls around a (w + 2 ch) opening,
// four lips of height H - ch narrowing it to w, and on each lip a square bar
// turned 45° whose upper face is the chamfer slope (every bar lies outside
// the w x w shaft and below the top).
void AppendFixture(double w, double ch, std::string* x) {
  const double L = kFixtureHalf, H = kFixtureHeight, W = w + 2 * ch;
  AppendBox(-L, -W / 2, -L, L, 0, H, x);
  AppendBox(W / 2, L, -L, L, 0, H, x);
  AppendBox(-W / 2, W / 2, -L, -W / 2, 0, H, x);
  AppendBox(-W / 2, W / 2, W / 2, L, 0, H, x);
  if (ch <= 0) return;
  AppendBox(-W / 2, -w / 2, -W / 2, W / 2, 0, H - ch, x);
  AppendBox(w / 2, W / 2, -W / 2, W / 2, 0, H - ch, x);
  AppendBox(-w / 2, w / 2, -W / 2, -w / 2, 0, H - ch, x);
  AppendBox(-w / 2, w / 2, w / 2, W / 2, 0, H - ch, x);
  const double a = ch / std::sqrt(2.0);  // half side of the bar's square section
  const double c = std::cos(M_PI / 8), s = std::sin(M_PI / 8);
  for (double sign : {-1.0, 1.0}) {
    absl::StrAppendFormat(x,
                          "      <geom class=\"static\" type=\"box\" pos=\"%g 0 %g\" "
                          "quat=\"%g 0 %g 0\" size=\"%g %g %g\"/>\n",
                          sign * W / 2, H - ch, c, s, a, W / 2, a);
    absl::StrAppendFormat(x,
                          "      <geom class=\"static\" type=\"box\" pos=\"0 %g %g\" "
                          "quat=\"%g %g 0 0\" size=\"%g %g %g\"/>\n",
                          sign * W / 2, H - ch, c, s, W / 2, a, a);
  }
}

// Contact: stiff (time constant 2 timesteps) and hard (impedance 0.99 from
// the first 0.1 mm), so a peg pressed with tens of newtons sinks about 0.1 mm
// into a wall; the defaults (0.02 s, 0.9) let it sink millimetres, more than
// the clearances. The arm's links and hand collide with the world and the
// pegs, never with each other; the pedestal and first link with nothing.
std::string BuildXml(const v1::MultiInsertionConfig& c) {
  std::string x;
  absl::StrAppendFormat(&x, R"(<mujoco model="multi_insertion">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="%g" integrator="Euler" cone="pyramidal"/>
  <default>
    <geom solref="0.004 1" solimp="0.99 0.995 0.0001" friction="0.3 0.005 0.0001"/>
    <default class="static"><geom contype="1" conaffinity="0"/></default>
    <default class="peg"><geom contype="2" conaffinity="7"/></default>
    <default class="arm">
      <geom contype="4" conaffinity="1"/>
      <joint armature="0.05" damping="0.5"/>
    </default>
  </default>
  <worldbody>
    <geom name="table" class="static" type="plane" size="1 1 0.01"/>
)",
                        kTimestep);
  // Fixtures (see AppendFixture), the table as each hole's bottom.
  for (int k = 0; k < kNumPegs; ++k) {
    absl::StrAppendFormat(&x, "    <body name=\"hole%d\" mocap=\"true\" pos=\"%g %g 0\">\n", k + 1,
                          kHoleNominal[k][0], kHoleNominal[k][1]);
    AppendFixture(HoleWidth(c, k), c.chamfer_mm() * 1e-3, &x);
    x += "    </body>\n";
  }
  // The arm (capsule_arm.h): a pedestal, then one capsule per link. Its
  // bodies sit in the world body, as they always have in this model.
  CapsuleArmSpec arm;
  arm.base_body = false;
  AppendCapsuleArmBodies(arm, &x);
  for (int k = 0; k < kNumPegs; ++k) {
    absl::StrAppendFormat(&x, R"(    <body name="peg%d" pos="%g %g %g">
      <freejoint/>
      <geom class="peg" type="box" size="%g %g %g" mass="%g"/>
    </body>
)",
                          k + 1, kPegNominal[k][0], kPegNominal[k][1], kPegHalfHeight, kPegHalf,
                          kPegHalf, kPegHalfHeight, kPegMass);
  }
  x += "  </worldbody>\n  <actuator>\n";
  AppendCapsuleArmActuators(arm, &x);
  x += "  </actuator>\n</mujoco>\n";
  return x;
}

}  // namespace

// ---------------------------------------------------------------------------
// Task.

MultiInsertionTask::MultiInsertionTask(const v1::TaskConfig& config, MjModelPtr model, int substeps)
    : config_(config), model_(std::move(model)) {
  spec_.name = "multi_insertion";
  spec_.obs_dim = kObsDim + (config.multi_insertion().relative_features() ? kRelativeDim : 0);
  AppendCapsuleArmObsKeys("robot0", &spec_.obs_keys);
  spec_.obs_keys.insert(spec_.obs_keys.end(),
                        {{"pegs_pose", 7 * kNumPegs}, {"holes_xy", 2 * kNumPegs}});
  if (spec_.obs_dim > kObsDim) {
    spec_.obs_keys.insert(spec_.obs_keys.end(),
                          {{"pegs_from_eef", 3 * kNumPegs}, {"holes_from_pegs", 2 * kNumPegs}});
  }
  spec_.action_dim = kActionDim;
  spec_.horizon = 16;
  SetTaskFacts(config, &spec_);  // name, stage count, episode limit
  spec_.substeps = substeps;
  spec_.control_dt = kSubsteps * kTimestep;
  const v1::MultiInsertionConfig& c = config.multi_insertion();
  const mjModel* m = model_.get();
  site_ = RequireId(m, mjOBJ_SITE, "grip");
  for (int k = 0; k < kNumPegs; ++k) {
    hole_width_[k] = HoleWidth(c, k);
    const std::string n = std::to_string(k + 1);
    const int peg = RequireId(m, mjOBJ_BODY, ("peg" + n).c_str());
    peg_qpos_[k] = m->jnt_qposadr[m->body_jntadr[peg]];
    hole_mocap_[k] = m->body_mocapid[RequireId(m, mjOBJ_BODY, ("hole" + n).c_str())];
  }
  finger_qpos_[0] = m->jnt_qposadr[RequireId(m, mjOBJ_JOINT, "finger_l")];
  finger_qpos_[1] = m->jnt_qposadr[RequireId(m, mjOBJ_JOINT, "finger_r")];
  max_step_ = c.max_step_mm() * 1e-3;
  max_rot_ = c.max_rotation_deg() * M_PI / 180.0;
  jitter_ = c.randomization_mm() * 1e-3;
  yaw_range_ = c.peg_yaw_deg() * M_PI / 180.0;
}

// ---------------------------------------------------------------------------
// Environment.

MultiInsertionEnv::MultiInsertionEnv(const MultiInsertionTask* task)
    : task_(task),
      d_(mj_makeData(task->model())),
      jac_(6 * task->model()->nv),
      jminv_(6 * task->model()->nv) {}

void MultiInsertionEnv::Reset(Rng* rng) {
  const mjModel* m = task_->model();
  mjData* d = d_.get();
  mj_resetData(m, d);
  auto jitter = [&] { return (2 * rng->Uniform() - 1) * task_->jitter(); };
  // With shared_jitter one offset per rack (pegs) and per plate (holes).
  const bool shared = task_->config().multi_insertion().shared_jitter();
  // (Drawn only then, so the default task's episodes are unchanged.)
  double plate[2] = {0, 0}, rack[2] = {0, 0};
  if (shared) {
    for (double& v : plate) v = jitter();
    for (double& v : rack) v = jitter();
  }
  for (int k = 0; k < kNumPegs; ++k) {
    const double dx = shared ? plate[0] : jitter(), dy = shared ? plate[1] : jitter();
    hole_[k] = {kHoleNominal[k][0] + dx, kHoleNominal[k][1] + dy};
    const int mc = task_->hole_mocap(k);
    d->mocap_pos[3 * mc + 0] = hole_[k][0];
    d->mocap_pos[3 * mc + 1] = hole_[k][1];
    d->mocap_pos[3 * mc + 2] = 0.0;
  }
  for (int k = 0; k < kNumPegs; ++k) {
    mjtNum* q = d->qpos + task_->peg_qpos(k);
    q[0] = kPegNominal[k][0] + (shared ? rack[0] : jitter());
    q[1] = kPegNominal[k][1] + (shared ? rack[1] : jitter());
    q[2] = kPegHalfHeight;
    const double yaw = (2 * rng->Uniform() - 1) * task_->yaw_range();
    q[3] = std::cos(yaw / 2);
    q[4] = 0.0;
    q[5] = 0.0;
    q[6] = std::sin(yaw / 2);
  }
  // Arm near home, fingers open; the controller starts by holding this pose.
  for (int j = 0; j < kArmDofs; ++j) d->qpos[j] = kHome[j] + 0.1 * (rng->Uniform() - 0.5);
  for (int i = 0; i < 2; ++i) {
    d->qpos[task_->finger_qpos(i)] = kFingerOpen;
    d->ctrl[kArmDofs + i] = kFingerOpen;
  }
  mj_forward(m, d);
  RefreshEe();
  target_pos_ = ee_.pos;
  target_quat_ = ee_.quat;
  stages_ = 0;
}

void MultiInsertionEnv::RefreshEe() {
  const mjModel* m = task_->model();
  const mjData* d = d_.get();
  const int s = task_->site();
  for (int i = 0; i < 3; ++i) ee_.pos[i] = d->site_xpos[3 * s + i];
  for (int i = 0; i < 9; ++i) ee_.mat[i] = d->site_xmat[9 * s + i];
  mju_mat2Quat(ee_.quat.data(), ee_.mat);
  mj_jacSite(m, d, jac_.data(), jac_.data() + 3 * m->nv, s);
  for (int i = 0; i < 3; ++i) {
    double v = 0, w = 0;
    for (int j = 0; j < kHandTreeDofs; ++j) {
      v += jac_[i * m->nv + j] * d->qvel[j];
      w += jac_[(3 + i) * m->nv + j] * d->qvel[j];
    }
    ee_.linvel[i] = v;
    ee_.angvel[i] = w;
  }
}

[[gnu::always_inline]] inline bool MultiInsertionEnv::Inserted(int k) const {
  const Vec3 b = peg_bottom(k);
  const double half = task_->hole_width(k) / 2;
  return b[2] < kFixtureHeight - kInsertDepth && std::abs(b[0] - hole_[k][0]) < half &&
         std::abs(b[1] - hole_[k][1]) < half;
}

void MultiInsertionEnv::Observe(float* obs) const {
  int o = 0;
  auto put = [&](double v) { obs[o++] = static_cast<float>(v); };
  for (int i = 0; i < 3; ++i) put(ee_.pos[i]);
  for (int c = 0; c < 2; ++c) {
    for (int r = 0; r < 3; ++r) put(ee_.mat[3 * r + c]);
  }
  for (int i = 0; i < 3; ++i) put(ee_.linvel[i]);
  for (int i = 0; i < 3; ++i) put(ee_.angvel[i]);
  put(finger_opening());
  for (int i = 0; i < 3; ++i) put(target_pos_[i] - ee_.pos[i]);
  const Vec3 rot = RotationError(target_quat_, ee_.quat);
  for (int i = 0; i < 3; ++i) put(rot[i]);
  for (int k = 0; k < kNumPegs; ++k) {
    const Vec3 p = peg_pos(k);
    const Quat q = peg_quat(k);
    for (double v : p) put(v);
    for (double v : q) put(v);
  }
  for (int k = 0; k < kNumPegs; ++k) {
    put(hole_[k][0]);
    put(hole_[k][1]);
  }
  if (task_->spec().obs_dim == kObsDim) return;
  // Clipped so that min-max normalisation keeps millimetre resolution where
  // it matters (grasping, aligning over the hole); far away the absolute
  // poses above still say where things are.
  for (int k = 0; k < kNumPegs; ++k) {
    const Vec3 p = peg_pos(k);
    for (int i = 0; i < 3; ++i) put(std::clamp(p[i] - ee_.pos[i], -kReachClip, kReachClip));
  }
  for (int k = 0; k < kNumPegs; ++k) {
    const Vec3 b = peg_bottom(k);
    for (int i = 0; i < 2; ++i) put(std::clamp(hole_[k][i] - b[i], -kAlignClip, kAlignClip));
  }
}

void MultiInsertionEnv::Control(const float* action) {
  const mjModel* m = task_->model();
  mjData* d = d_.get();
  // Move the target pose, then keep it within a lead of the hand so that a
  // blocked hand never winds up an unbounded force.
  for (int i = 0; i < 3; ++i) {
    double t = target_pos_[i] + action[i] * task_->max_step();
    t = std::clamp(t, ee_.pos[i] - kLeadPos, ee_.pos[i] + kLeadPos);
    target_pos_[i] = std::clamp(t, kTargetLo[i], kTargetHi[i]);
  }
  const mjtNum omega[3] = {action[3] * task_->max_rot(), action[4] * task_->max_rot(),
                           action[5] * task_->max_rot()};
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
  d->ctrl[kArmDofs] = d->ctrl[kArmDofs + 1] = kFingerOpen * (1.0 - grip) / 2;

  // The controller runs at the physics rate: mj_step1 computes kinematics,
  // the mass matrix factor and qfrc_bias for the current state, then the
  // torques are set and mj_step2 integrates.
  for (int s = 0; s < task_->spec().substeps; ++s) {
    mj_step1(m, d);
    ApplyOsc();
    mj_step2(m, d);
  }
  // Positions after the last integration (mj_step2 leaves them stale).
  mj_kinematics(m, d);
  mj_comPos(m, d);
  RefreshEe();
  while (stages_ < kNumPegs && Inserted(stages_)) ++stages_;
}

// The same controller as CapsuleArmController::ApplyTorques (capsule_arm.h says
// why this copy stays for now); tests/actor/golden_trace_test.cc holds it to
// its published bits. Forced inline into Control, as it always was when the
// class had internal linkage: the inlined code rounds as published.
[[gnu::always_inline]] inline void MultiInsertionEnv::ApplyOsc() {
  const mjModel* m = task_->model();
  mjData* d = d_.get();
  const int nv = m->nv, s = task_->site();
  // jac_ rows: 3 translational, then 3 rotational, nv columns each.
  mj_jacSite(m, d, jac_.data(), jac_.data() + 3 * nv, s);
  // Rows of J M⁻¹ (M is symmetric, so solving M X = Jᵀ row by row).
  mj_solveM(m, d, jminv_.data(), jac_.data(), 6);

  Eigen::Matrix<double, 6, 6> lambda_inv;
  Eigen::Matrix<double, 6, kArmDofs> J;
  Eigen::Matrix<double, 6, kArmDofs> JMinv;
  for (int r = 0; r < 6; ++r) {
    for (int j = 0; j < kArmDofs; ++j) {
      J(r, j) = jac_[r * nv + j];
      JMinv(r, j) = jminv_[r * nv + j];
    }
  }
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      double sum = 0;
      for (int j = 0; j < kHandTreeDofs; ++j) sum += jminv_[r * nv + j] * jac_[c * nv + j];
      lambda_inv(r, c) = sum;
    }
  }
  lambda_inv.diagonal().array() += kLambdaReg;
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> lambda_inv_ldlt(lambda_inv);

  Eigen::Matrix<double, kArmDofs, 1> qd, q;
  for (int j = 0; j < kArmDofs; ++j) {
    q(j) = d->qpos[j];
    qd(j) = d->qvel[j];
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
  Eigen::Matrix<double, kArmDofs, 1> tau = J.transpose() * force;

  // Posture torque projected into the dynamically consistent null space:
  // τ0 - Jᵀ Λ J M⁻¹ τ0.
  Eigen::Matrix<double, kArmDofs, 1> tau0;
  for (int j = 0; j < kArmDofs; ++j) tau0(j) = kKpNull * (kHome[j] - q(j)) - kKdNull * qd(j);
  tau += tau0 - J.transpose() * lambda_inv_ldlt.solve(JMinv * tau0);

  for (int j = 0; j < kArmDofs; ++j) {
    d->ctrl[j] = std::clamp(tau(j) + d->qfrc_bias[j], -kTorqueLimit[j], kTorqueLimit[j]);
  }
}

}  // namespace multi_insertion_internal

absl::StatusOr<std::unique_ptr<Task>> MakeMultiInsertion(const v1::TaskConfig& config) {
  using multi_insertion_internal::BuildXml;
  using multi_insertion_internal::kNumPegs;
  using multi_insertion_internal::kSubsteps;
  using multi_insertion_internal::kTimestep;
  using multi_insertion_internal::MultiInsertionTask;
  const v1::MultiInsertionConfig& c = config.multi_insertion();
  auto bad = [](const std::string& m) {
    return absl::InvalidArgumentError(absl::StrCat("multi_insertion: ", m));
  };
  const double clearances[kNumPegs] = {c.peg1_clearance_mm(), c.peg2_clearance_mm(),
                                       c.peg3_clearance_mm()};
  for (int k = 0; k < kNumPegs; ++k) {
    const double v = clearances[k];
    const bool ok = v <= 12.0 && (c.allow_interference() ? v > -5.0 : v > 0.0);
    if (!ok) {
      return bad(
          absl::StrCat("peg", k + 1, "_clearance_mm must be in (0, 12] millimetres, got ", v,
                       c.allow_interference() ? " (with allow_interference: (-5, 12])" : ""));
    }
  }
  if (!(c.clearance_scale() > 0.0 && c.clearance_scale() <= 4.0)) {
    return bad(absl::StrCat("clearance_scale must be in (0, 4], got ", c.clearance_scale()));
  }
  for (int k = 0; k < kNumPegs; ++k) {
    // Keeps every fixture wall at least 15 mm thick.
    const double scaled = clearances[k] * c.clearance_scale();
    if (!(scaled <= 20.0)) {
      return bad(absl::StrCat("peg", k + 1, "_clearance_mm x clearance_scale must be <= 20 ",
                              "millimetres, got ", scaled));
    }
  }
  // Beyond 40 mm neighbouring fixtures could overlap.
  if (!(c.randomization_mm() >= 0.0 && c.randomization_mm() <= 40.0)) {
    return bad(absl::StrCat("randomization_mm must be in [0, 40], got ", c.randomization_mm()));
  }
  if (!(c.chamfer_mm() >= 0.0 && c.chamfer_mm() <= 5.0)) {
    return bad(absl::StrCat("chamfer_mm must be in [0, 5], got ", c.chamfer_mm()));
  }
  if (!(c.peg_yaw_deg() >= 0.0 && c.peg_yaw_deg() <= 40.0)) {
    return bad(absl::StrCat("peg_yaw_deg must be in [0, 40], got ", c.peg_yaw_deg()));
  }
  if (!(c.max_step_mm() > 0.0 && c.max_step_mm() <= 20.0)) {
    return bad(absl::StrCat("max_step_mm must be in (0, 20], got ", c.max_step_mm()));
  }
  if (!(c.max_rotation_deg() > 0.0 && c.max_rotation_deg() <= 15.0)) {
    return bad(absl::StrCat("max_rotation_deg must be in (0, 15], got ", c.max_rotation_deg()));
  }
  auto model = LoadModelFromXml("multi_insertion", BuildXml(c));
  if (!model.ok()) return model.status();
  auto substeps =
      ApplyPhysicsConfig("multi_insertion", config.physics(), kSubsteps * kTimestep, model->get());
  if (!substeps.ok()) return substeps.status();
  return std::unique_ptr<Task>(new MultiInsertionTask(config, std::move(*model), *substeps));
}

}  // namespace dehp::actor
