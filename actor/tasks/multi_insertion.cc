#include "actor/tasks/multi_insertion.h"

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
#include "actor/tasks/capsule_arm_osc.h"
#include "actor/tasks/multi_insertion_internal.h"

namespace dehp::actor {
namespace multi_insertion_internal {
namespace {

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
// Nominal layout in front of the arm; pegs and holes in reversed order so
// every transport crosses the workspace.
constexpr double kPegNominal[kNumPegs][2] = {{0.40, 0.15}, {0.40, 0.0}, {0.40, -0.15}};
constexpr double kHoleNominal[kNumPegs][2] = {{0.58, -0.15}, {0.58, 0.0}, {0.58, 0.15}};

// The controller is CapsuleArmController (capsule_arm.h: the target's lead on
// the hand; capsule_arm_osc.h: gains, home posture, torque limits); the
// target stays in this box.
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
  arm_ids_ = FindCapsuleArm(m, "");
  arm_limits_.max_step = max_step_;
  arm_limits_.max_rot = max_rot_;
  for (int i = 0; i < 3; ++i) {
    arm_limits_.target_lo[i] = kTargetLo[i];
    arm_limits_.target_hi[i] = kTargetHi[i];
  }
  jitter_ = c.randomization_mm() * 1e-3;
  yaw_range_ = c.peg_yaw_deg() * M_PI / 180.0;
}

// ---------------------------------------------------------------------------
// Environment.

MultiInsertionEnv::MultiInsertionEnv(const MultiInsertionTask* task)
    : task_(task),
      d_(mj_makeData(task->model())),
      arm_(task->model(), task->arm_ids(), task->arm_limits()) {}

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
  double u[kArmDofs];
  for (double& v : u) v = rng->Uniform();
  arm_.SetHomePosture(u, d);
  mj_forward(m, d);
  arm_.Hold(d);
  stages_ = 0;
}

[[gnu::always_inline]] inline bool MultiInsertionEnv::Inserted(int k) const {
  const Vec3 b = peg_bottom(k);
  const double half = task_->hole_width(k) / 2;
  return b[2] < kFixtureHeight - kInsertDepth && std::abs(b[0] - hole_[k][0]) < half &&
         std::abs(b[1] - hole_[k][1]) < half;
}

void MultiInsertionEnv::Observe(float* obs) const {
  arm_.Observe(d_.get(), obs);
  int o = kCapsuleArmObsDim;
  auto put = [&](double v) { obs[o++] = static_cast<float>(v); };
  const EeState& ee = arm_.ee();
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
    for (int i = 0; i < 3; ++i) put(std::clamp(p[i] - ee.pos[i], -kReachClip, kReachClip));
  }
  for (int k = 0; k < kNumPegs; ++k) {
    const Vec3 b = peg_bottom(k);
    for (int i = 0; i < 2; ++i) put(std::clamp(hole_[k][i] - b[i], -kAlignClip, kAlignClip));
  }
}

void MultiInsertionEnv::Control(const float* action) {
  const mjModel* m = task_->model();
  mjData* d = d_.get();
  arm_.Command(action, d);
  // The controller runs at the physics rate: mj_step1 computes kinematics,
  // the mass matrix factor and qfrc_bias for the current state, then the
  // torques are set and mj_step2 integrates.
  for (int s = 0; s < task_->spec().substeps; ++s) {
    mj_step1(m, d);
    arm_.ApplyTorques(d);
    mj_step2(m, d);
  }
  // Positions after the last integration (mj_step2 leaves them stale).
  mj_kinematics(m, d);
  mj_comPos(m, d);
  arm_.Refresh(d);
  while (stages_ < kNumPegs && Inserted(stages_)) ++stages_;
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
