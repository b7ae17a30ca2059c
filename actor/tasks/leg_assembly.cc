// leg_assembly: model, environment, stages and MakeLegAssembly; the expert is
// in leg_assembly_expert.cc (leg_assembly.h describes the task).
#include "actor/tasks/leg_assembly.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/mujoco_util.h"
#include "actor/tasks/capsule_arm.h"
#include "actor/tasks/capsule_arm_osc.h"
#include "actor/tasks/leg_assembly_internal.h"
#include "common/rng.h"

namespace dehp::actor {
namespace leg_assembly_internal {
namespace {

void AppendGeomBox(const char* cls, double px, double py, double pz, double qw, double qx,
                   double qy, double qz, double sx, double sy, double sz, double mass,
                   std::string* x) {
  absl::StrAppendFormat(x,
                        "      <geom class=\"%s\" type=\"box\" pos=\"%g %g %g\" "
                        "quat=\"%g %g %g %g\" size=\"%g %g %g\"",
                        cls, px, py, pz, qw, qx, qy, qz, sx, sy, sz);
  if (mass > 0) absl::StrAppendFormat(x, " mass=\"%g\"", mass);
  *x += "/>\n";
}

// An axis-aligned box by its extents.
void AppendExtents(const char* cls, double x0, double x1, double y0, double y1, double z0,
                   double z1, double mass, std::string* x) {
  AppendGeomBox(cls, (x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2, 1, 0, 0, 0, (x1 - x0) / 2,
                (y1 - y0) / 2, (z1 - z0) / 2, mass, x);
}

// The tabletop, in its body frame (top at z = kTopHeight): a square frame
// around an octagon of slabs whose inner faces are the bore (the slabs reach
// kBoreOuter, past the frame's opening, so the two overlap without a gap).
void AppendTabletop(std::string* x) {
  const double L = kTopHalf, o = 0.030, H = kTopHeight;
  AppendExtents("static", -L, -o, -L, L, 0, H, 0, x);
  AppendExtents("static", o, L, -L, L, 0, H, 0, x);
  AppendExtents("static", -o, o, -L, -o, 0, H, 0, x);
  AppendExtents("static", -o, o, o, L, 0, H, 0, x);
  const double w = kBoreOuter * std::tan(M_PI / 8);
  for (int k = 0; k < 8; ++k) {
    const double th = k * M_PI / 4, c = (kBoreApothem + kBoreOuter) / 2;
    AppendGeomBox("static", c * std::cos(th), c * std::sin(th), H / 2, std::cos(th / 2), 0, 0,
                  std::sin(th / 2), (kBoreOuter - kBoreApothem) / 2, w, H / 2, 0, x);
  }
}

// The insert's recess, in the insert's frame (floor at z = 0): a floor plate,
// then, as multi_insertion's fixtures, four walls around a (w + 2 ch) opening,
// four lips of height depth - ch narrowing it to w, and on each lip a square
// bar turned 45° whose upper face is the chamfer slope.
void AppendInsert(double w, double ch, std::string* x) {
  const int pieces = ch > 0 ? 13 : 5;
  const double m = kInsertMass / pieces, D = kKeyDepth, W = w + 2 * ch, R = W / 2 + kKeyWall;
  AppendExtents("insert", -R, R, -R, R, -0.004, 0, m, x);
  AppendExtents("insert", -R, -W / 2, -R, R, 0, D, m, x);
  AppendExtents("insert", W / 2, R, -R, R, 0, D, m, x);
  AppendExtents("insert", -W / 2, W / 2, -R, -W / 2, 0, D, m, x);
  AppendExtents("insert", -W / 2, W / 2, W / 2, R, 0, D, m, x);
  if (ch <= 0) return;
  AppendExtents("insert", -W / 2, -w / 2, -W / 2, W / 2, 0, D - ch, m, x);
  AppendExtents("insert", w / 2, W / 2, -W / 2, W / 2, 0, D - ch, m, x);
  AppendExtents("insert", -w / 2, w / 2, -W / 2, -w / 2, 0, D - ch, m, x);
  AppendExtents("insert", -w / 2, w / 2, w / 2, W / 2, 0, D - ch, m, x);
  const double a = ch / std::sqrt(2.0);
  const double c = std::cos(M_PI / 8), s = std::sin(M_PI / 8);
  for (double sign : {-1.0, 1.0}) {
    AppendGeomBox("insert", sign * W / 2, 0, D - ch, c, 0, s, 0, a, W / 2, a, m, x);
    AppendGeomBox("insert", 0, sign * W / 2, D - ch, c, s, 0, 0, W / 2, a, a, m, x);
  }
}

// Contact: stiff and hard as in the other arm tasks.
std::string BuildXml(const v1::LegAssemblyConfig& c) {
  const double w = 2 * kLegHalf + c.key_clearance_mm() * 1e-3;
  const double pitch = c.thread_pitch_mm() * 1e-3;
  const double travel = c.turns() * pitch + 0.005;  // slide range below its start
  std::string x;
  absl::StrAppendFormat(&x, R"(<mujoco model="leg_assembly">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="%g" integrator="Euler" cone="pyramidal"/>
  <default>
    <geom solref="0.004 1" solimp="0.99 0.995 0.0001" friction="0.3 0.005 0.0001"/>
    <default class="static"><geom contype="1" conaffinity="0"/></default>
    <default class="insert"><geom contype="1" conaffinity="0"/></default>
    <default class="leg"><geom contype="2" conaffinity="7"/></default>
  </default>
  <worldbody>
    <geom name="table" class="static" type="plane" size="1 1 0.01"/>
    <body name="tabletop" mocap="true" pos="%g %g 0">
)",
                        kTimestep, kTopNominal[0], kTopNominal[1]);
  AppendTabletop(&x);
  absl::StrAppendFormat(&x, R"(      <body name="insert" pos="0 0 %g">
        <joint name="insert_slide" type="slide" axis="0 0 1" range="%g 0.001" armature="2"/>
        <joint name="insert_turn" type="hinge" axis="0 0 -1" frictionloss="%g" damping="0.02"
               armature="0.001" solreffriction="0.004 1" solimpfriction="0.99 0.999 0.0001"/>
)",
                        kFloorZ, -travel, c.thread_friction_nm());
  AppendInsert(w, c.chamfer_mm() * 1e-3, &x);
  x += "      </body>\n    </body>\n";
  CapsuleArmSpec arm;
  arm.prefix = "";
  AppendCapsuleArmBodies(arm, &x);
  absl::StrAppendFormat(&x, R"(    <body name="leg" pos="%g %g %g">
      <freejoint/>
      <geom class="leg" type="box" size="%g %g %g" mass="%g"/>
    </body>
  </worldbody>
  <equality>
    <joint joint1="insert_slide" joint2="insert_turn" polycoef="0 %.12g 0 0 0" solref="0.004 1"
           solimp="0.99 0.995 0.0001"/>
  </equality>
  <actuator>
)",
                        kLegNominal[0], kLegNominal[1], kLegHalfLen, kLegHalf, kLegHalf,
                        kLegHalfLen, kLegMass, -pitch / (2 * M_PI));
  AppendCapsuleArmActuators(arm, &x);
  x += "  </actuator>\n</mujoco>\n";
  return x;
}

}  // namespace

LegAssemblyTask::LegAssemblyTask(const v1::TaskConfig& config, MjModelPtr model, int substeps)
    : config_(config), model_(std::move(model)) {
  const v1::LegAssemblyConfig& c = config.leg_assembly();
  spec_.obs_dim = kObsDim;
  AppendCapsuleArmObsKeys("robot0", &spec_.obs_keys);
  spec_.obs_keys.insert(spec_.obs_keys.end(),
                        {{"leg_pose", 7}, {"tabletop_pose", 7}, {"insert_pose", 7}});
  spec_.action_dim = kActionDim;
  spec_.horizon = 32;
  SetTaskFacts(config, &spec_);  // name, stage count, episode limit
  spec_.substeps = substeps;
  spec_.control_dt = kSubsteps * kTimestep;
  const mjModel* m = model_.get();
  arm_ids_ = FindCapsuleArm(m, "");
  limits_.max_step = c.max_step_mm() * 1e-3;
  limits_.max_rot = c.max_rotation_deg() * M_PI / 180.0;
  for (int i = 0; i < 3; ++i) {
    limits_.target_lo[i] = kTargetLo[i];
    limits_.target_hi[i] = kTargetHi[i];
  }
  finger_body_[0] = RequireId(m, mjOBJ_BODY, "finger_l");
  finger_body_[1] = RequireId(m, mjOBJ_BODY, "finger_r");
  leg_body_ = RequireId(m, mjOBJ_BODY, "leg");
  leg_qpos_ = m->jnt_qposadr[m->body_jntadr[leg_body_]];
  top_mocap_ = m->body_mocapid[RequireId(m, mjOBJ_BODY, "tabletop")];
  insert_body_ = RequireId(m, mjOBJ_BODY, "insert");
  turn_qpos_ = m->jnt_qposadr[RequireId(m, mjOBJ_JOINT, "insert_turn")];
  jitter_ = c.randomization_mm() * 1e-3;
  leg_yaw_ = c.leg_yaw_deg() * M_PI / 180.0;
  table_yaw_ = c.table_yaw_deg() * M_PI / 180.0;
  turns_angle_ = c.turns() * 2 * M_PI;
  key_width_ = 2 * kLegHalf + c.key_clearance_mm() * 1e-3;
}

// ---------------------------------------------------------------------------
// Environment.

LegAssemblyEnv::LegAssemblyEnv(const LegAssemblyTask* task)
    : task_(task),
      d_(mj_makeData(task->model())),
      arm_(task->model(), task->arm_ids(), task->limits()) {}

void LegAssemblyEnv::Reset(Rng* rng) {
  const mjModel* m = task_->model();
  mjData* d = d_.get();
  mj_resetData(m, d);
  auto jitter = [&] { return (2 * rng->Uniform() - 1) * task_->jitter(); };
  mjtNum* q = d->qpos + task_->leg_qpos();
  q[0] = kLegNominal[0] + jitter();
  q[1] = kLegNominal[1] + jitter();
  q[2] = kLegHalfLen;
  const double leg_yaw = (2 * rng->Uniform() - 1) * task_->leg_yaw_range();
  q[3] = std::cos(leg_yaw / 2);
  q[4] = q[5] = 0.0;
  q[6] = std::sin(leg_yaw / 2);
  const int mc = task_->top_mocap();
  d->mocap_pos[3 * mc + 0] = kTopNominal[0] + jitter();
  d->mocap_pos[3 * mc + 1] = kTopNominal[1] + jitter();
  d->mocap_pos[3 * mc + 2] = 0.0;
  const double top_yaw = (2 * rng->Uniform() - 1) * task_->table_yaw_range();
  d->mocap_quat[4 * mc + 0] = std::cos(top_yaw / 2);
  d->mocap_quat[4 * mc + 1] = d->mocap_quat[4 * mc + 2] = 0.0;
  d->mocap_quat[4 * mc + 3] = std::sin(top_yaw / 2);
  double u[kCapsuleArmJoints];
  for (double& v : u) v = rng->Uniform();
  arm_.SetHomePosture(u, d);
  mj_forward(m, d);
  arm_.Hold(d);
  stages_ = 0;
}

Vec3 LegAssemblyEnv::leg_pos() const {
  const mjtNum* q = d_->qpos + task_->leg_qpos();
  return {q[0], q[1], q[2]};
}

Quat LegAssemblyEnv::leg_quat() const {
  const mjtNum* q = d_->qpos + task_->leg_qpos() + 3;
  const double s = q[0] < 0 ? -1.0 : 1.0;  // q and -q are the same rotation
  return {s * q[0], s * q[1], s * q[2], s * q[3]};
}

Vec3 LegAssemblyEnv::leg_axis() const {
  const Quat q = leg_quat();
  const mjtNum z[3] = {0, 0, 1};
  Vec3 u;
  mju_rotVecQuat(u.data(), z, q.data());
  return u;
}

Vec3 LegAssemblyEnv::leg_bottom() const {
  const Vec3 c = leg_pos(), u = leg_axis();
  return {c[0] - kLegHalfLen * u[0], c[1] - kLegHalfLen * u[1], c[2] - kLegHalfLen * u[2]};
}

Vec3 LegAssemblyEnv::insert_pos() const {
  const mjtNum* p = d_->xpos + 3 * task_->insert_body();
  return {p[0], p[1], p[2]};
}

double LegAssemblyEnv::insert_yaw() const { return YawOf(d_->xmat + 9 * task_->insert_body()); }

double LegAssemblyEnv::insert_angle() const { return d_->qpos[task_->turn_qpos()]; }

bool LegAssemblyEnv::Held() const {
  if (leg_pos()[2] < kLegHalfLen + kLiftZ) return false;
  const mjModel* m = task_->model();
  bool touch[2] = {false, false};
  for (int c = 0; c < d_->ncon; ++c) {
    const int b1 = m->geom_bodyid[d_->contact[c].geom1], b2 = m->geom_bodyid[d_->contact[c].geom2];
    for (int i = 0; i < 2; ++i) {
      const int f = task_->finger_body(i), leg = task_->leg_body();
      if ((b1 == leg && b2 == f) || (b1 == f && b2 == leg)) touch[i] = true;
    }
  }
  return touch[0] && touch[1];
}

bool LegAssemblyEnv::Seated() const {
  const Vec3 v = Sub(leg_bottom(), insert_pos());
  return v[2] <= kSeatedZ && std::hypot(v[0], v[1]) <= kSeatedRadial &&
         std::acos(std::clamp(leg_axis()[2], -1.0, 1.0)) <= kSeatedTilt;
}

bool LegAssemblyEnv::StageReached(int stage) const {
  if (stage == 0) return Held();
  if (stage == 1) return Seated();
  return Seated() && insert_angle() >= task_->turns_angle();
}

void LegAssemblyEnv::Observe(float* obs) const {
  arm_.Observe(d_.get(), obs);
  int o = kCapsuleArmObsDim;
  auto put = [&](double v) { obs[o++] = static_cast<float>(v); };
  for (double v : leg_pos()) put(v);
  for (double v : leg_quat()) put(v);
  const int mc = task_->top_mocap();
  put(d_->mocap_pos[3 * mc + 0]);
  put(d_->mocap_pos[3 * mc + 1]);
  put(d_->mocap_pos[3 * mc + 2] + kTopHeight);
  const double s = d_->mocap_quat[4 * mc] < 0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) put(s * d_->mocap_quat[4 * mc + i]);
  for (double v : insert_pos()) put(v);
  const mjtNum* iq = d_->xquat + 4 * task_->insert_body();
  const double si = iq[0] < 0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) put(si * iq[i]);
}

void LegAssemblyEnv::Control(const float* action) {
  const mjModel* m = task_->model();
  mjData* d = d_.get();
  // The 6-D rotation: columns e_x + s r[0..3) and e_y + s r[3..6), made
  // orthonormal, then as a world-frame axis-angle in units of max_rot.
  const double s = task_->limits().max_rot;
  mjtNum c0[3], c1[3], c2[3];
  for (int i = 0; i < 3; ++i) {
    c0[i] = (i == 0 ? 1.0 : 0.0) + s * action[3 + i];
    c1[i] = (i == 1 ? 1.0 : 0.0) + s * action[6 + i];
  }
  mju_normalize3(c0);
  mju_addToScl3(c1, c0, -mju_dot3(c0, c1));
  mju_normalize3(c1);
  mju_cross(c2, c0, c1);
  const mjtNum mat[9] = {c0[0], c1[0], c2[0], c0[1], c1[1], c2[1], c0[2], c1[2], c2[2]};
  mjtNum quat[4], omega[3];
  mju_mat2Quat(quat, mat);
  mju_quat2Vel(omega, quat, 1.0);
  float arm_action[kCapsuleArmActionDim];
  for (int i = 0; i < 3; ++i) {
    arm_action[i] = action[i];
    arm_action[3 + i] = static_cast<float>(std::clamp(omega[i] / s, -1.0, 1.0));
  }
  arm_action[6] = action[9];
  arm_.Command(arm_action, d);
  for (int k = 0; k < task_->spec().substeps; ++k) {
    mj_step1(m, d);
    arm_.ApplyTorques(d);
    mj_step2(m, d);
  }
  // Positions after the last integration (mj_step2 leaves them stale).
  mj_kinematics(m, d);
  mj_comPos(m, d);
  arm_.Refresh(d);
  while (stages_ < kNumStages && StageReached(stages_)) ++stages_;
}

}  // namespace leg_assembly_internal

absl::StatusOr<std::unique_ptr<Task>> MakeLegAssembly(const v1::TaskConfig& config) {
  using namespace leg_assembly_internal;  // NOLINT: the task's constants and classes
  const v1::LegAssemblyConfig& c = config.leg_assembly();
  auto bad = [](const std::string& m) {
    return absl::InvalidArgumentError(absl::StrCat("leg_assembly: ", m));
  };
  const bool clearance_ok = c.allow_interference()
                                ? c.key_clearance_mm() >= -4.0 && c.key_clearance_mm() <= 6.0
                                : c.key_clearance_mm() > 0.0 && c.key_clearance_mm() <= 6.0;
  if (!clearance_ok) {
    return bad(absl::StrCat("key_clearance_mm must be in (0, 6] millimetres",
                            c.allow_interference() ? " (with allow_interference: [-4, 6])" : "",
                            ", got ", c.key_clearance_mm()));
  }
  if (!(c.chamfer_mm() >= 0.0 && c.chamfer_mm() <= 3.0)) {
    return bad(absl::StrCat("chamfer_mm must be in [0, 3], got ", c.chamfer_mm()));
  }
  if (!(c.randomization_mm() >= 0.0 && c.randomization_mm() <= 40.0)) {
    return bad(absl::StrCat("randomization_mm must be in [0, 40], got ", c.randomization_mm()));
  }
  if (!(c.leg_yaw_deg() >= 0.0 && c.leg_yaw_deg() <= 45.0)) {
    return bad(absl::StrCat("leg_yaw_deg must be in [0, 45], got ", c.leg_yaw_deg()));
  }
  if (!(c.table_yaw_deg() >= 0.0 && c.table_yaw_deg() <= 30.0)) {
    return bad(absl::StrCat("table_yaw_deg must be in [0, 30], got ", c.table_yaw_deg()));
  }
  if (!(c.thread_pitch_mm() >= 1.0 && c.thread_pitch_mm() <= 8.0)) {
    return bad(absl::StrCat("thread_pitch_mm must be in [1, 8], got ", c.thread_pitch_mm()));
  }
  if (!(c.thread_friction_nm() > 0.0 && c.thread_friction_nm() <= 0.5)) {
    return bad(
        absl::StrCat("thread_friction_nm must be in (0, 0.5] N m (the grasp slips above "
                     "about 0.7), got ",
                     c.thread_friction_nm()));
  }
  if (!(c.turns() >= 0.25 && c.turns() <= 4.0)) {
    return bad(absl::StrCat("turns must be in [0.25, 4], got ", c.turns()));
  }
  // The insert's floor plate starts 10 mm above the table, which the leg
  // would otherwise reach before it is screwed in.
  if (!(c.turns() * c.thread_pitch_mm() <= 10.0)) {
    return bad(absl::StrCat("turns x thread_pitch_mm must be at most 10 mm of travel, got ",
                            c.turns(), " x ", c.thread_pitch_mm()));
  }
  if (!(c.max_step_mm() > 0.0 && c.max_step_mm() <= 20.0)) {
    return bad(absl::StrCat("max_step_mm must be in (0, 20], got ", c.max_step_mm()));
  }
  if (!(c.max_rotation_deg() > 0.0 && c.max_rotation_deg() <= 15.0)) {
    return bad(absl::StrCat("max_rotation_deg must be in (0, 15], got ", c.max_rotation_deg()));
  }
  auto model = LoadModelFromXml("leg_assembly", BuildXml(c));
  if (!model.ok()) return model.status();
  auto substeps =
      ApplyPhysicsConfig("leg_assembly", config.physics(), kSubsteps * kTimestep, model->get());
  if (!substeps.ok()) return substeps.status();
  return std::unique_ptr<Task>(new LegAssemblyTask(config, std::move(*model), *substeps));
}

}  // namespace dehp::actor
