#include "actor/tasks/bimanual_insertion.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/mujoco_util.h"
#include "actor/tasks/bimanual_insertion_internal.h"
#include "actor/tasks/capsule_arm.h"
#include "actor/tasks/capsule_arm_osc.h"

namespace dehp::actor {
namespace bimanual_insertion_internal {
namespace {

constexpr int kNumStages = 3;
constexpr double kTimestep = 0.002;
constexpr int kSubsteps = 20;  // 25 Hz control

constexpr int kObsDim = kNumArms * kCapsuleArmObsDim + 2 * 7 + 2 * 3;
constexpr int kActionDim = kNumArms * kCapsuleArmActionDim;

// More geometry, metres (bimanual_insertion_internal.h has the rest).
constexpr double kGripMass = 0.040, kBarrelMass = 0.012, kShaftMass = 0.003;  // kg
constexpr double kLiftZ = 0.05;                      // stage 1: object centre height
constexpr double kAlignAxialMax = 0.020;             // stage 2: tip at most this far out
constexpr double kAlignAngle = 10.0 * M_PI / 180.0;  // stage 2: axes within this

constexpr double kObjectNominal[kNumArms][2] = {{0.40, 0.12}, {0.70, -0.12}};
constexpr double kTargetLo[kNumArms][3] = {{0.15, -0.40, 0.02}, {0.30, -0.40, 0.02}};
constexpr double kTargetHi[kNumArms][3] = {{0.80, 0.40, 0.45}, {0.95, 0.40, 0.45}};
const char* const kPrefix[kNumArms] = {"syringe_arm_", "needle_arm_"};

// Collision bits: static 1, objects 2, syringe arm 4, needle arm 8. Each arm
// collides with the table, the objects and the other arm, not itself.
constexpr int kArmContype[kNumArms] = {4, 8};
constexpr int kArmConaffinity[kNumArms] = {1, 1 | 4};

void AppendBodyBox(const double pos[3], const double quat[4], const double size[3], double mass,
                   std::string* x) {
  absl::StrAppendFormat(x,
                        "      <geom class=\"object\" type=\"box\" pos=\"%g %g %g\" "
                        "quat=\"%g %g %g %g\" size=\"%g %g %g\" mass=\"%g\"/>\n",
                        pos[0], pos[1], pos[2], quat[0], quat[1], quat[2], quat[3], size[0],
                        size[1], size[2], mass);
}

// The syringe's barrel in its body frame (axis +x, grip box at the origin).
// An octagonal bore of apothem r: for each of 8 directions n in the yz plane
// a box spanning normal coordinates [r, kObjHalf] (each box reaches the outer
// octagon's side tangentially; neighbours overlap outside the bore, which is
// the intersection of the 8 half-spaces n·p < r). The chamfer section
// [mouth - ch, mouth] uses apothem r + ch plus one bar per side, a square
// section turned 45° about the side's tangent, whose face is the slope from
// (r, mouth - ch) to (r + ch, mouth), as in multi_insertion's fixtures.
void AppendBarrel(double r, double ch, std::string* x) {
  const int pieces = ch > 0 ? 24 : 8;
  const double mass = kBarrelMass / pieces;
  const double w = kObjHalf * std::tan(M_PI / 8);  // outer octagon's half side
  auto slabs = [&](double x0, double x1, double apothem) {
    for (int k = 0; k < 8; ++k) {
      const double th = k * M_PI / 4;
      const double c = (apothem + kObjHalf) / 2;
      const double pos[3] = {(x0 + x1) / 2, c * std::cos(th), c * std::sin(th)};
      const double quat[4] = {std::cos(th / 2), std::sin(th / 2), 0, 0};
      const double size[3] = {(x1 - x0) / 2, (kObjHalf - apothem) / 2, w};
      AppendBodyBox(pos, quat, size, mass, x);
    }
  };
  slabs(kGripHalfLen, kMouthX - ch, r);
  if (ch <= 0) return;
  slabs(kMouthX - ch, kMouthX, r + ch);
  const double a = ch / std::sqrt(2.0);
  for (int k = 0; k < 8; ++k) {
    const double th = k * M_PI / 4;
    const double pos[3] = {kMouthX - ch, (r + ch) * std::cos(th), (r + ch) * std::sin(th)};
    const mjtNum qx[4] = {std::cos(th / 2), std::sin(th / 2), 0, 0};
    const mjtNum qz[4] = {std::cos(M_PI / 8), 0, 0, std::sin(M_PI / 8)};
    mjtNum quat[4];
    mju_mulQuat(quat, qx, qz);
    const double size[3] = {a, a, w};
    AppendBodyBox(pos, quat, size, mass, x);
  }
}

// Contact: stiff and hard as in multi_insertion (a pressed part sinks about
// 0.1 mm into another, well under the 1 mm clearance).
std::string BuildXml(const v1::BimanualInsertionConfig& c) {
  std::string x;
  absl::StrAppendFormat(&x, R"(<mujoco model="bimanual_insertion">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="%g" integrator="Euler" cone="pyramidal" jacobian="sparse"/>
  <size nconmax="150" njmax="900"/>
  <default>
    <geom solref="0.004 1" solimp="0.99 0.995 0.0001" friction="0.3 0.005 0.0001"/>
    <default class="static"><geom contype="1" conaffinity="0"/></default>
    <default class="object"><geom contype="2" conaffinity="15"/></default>
  </default>
  <worldbody>
    <geom name="table" class="static" type="plane" size="1.5 1 0.01"/>
)",
                        kTimestep);
  for (int a = 0; a < kNumArms; ++a) {
    CapsuleArmSpec s{kPrefix[a],  kBase[a][0],    kBase[a][1],
                     kBase[a][2], kArmContype[a], kArmConaffinity[a]};
    AppendCapsuleArmBodies(s, &x);
  }
  const double origin[3] = {0, 0, 0}, unit[4] = {1, 0, 0, 0};
  const double grip[3] = {kGripHalfLen, kObjHalf, kObjHalf};
  absl::StrAppendFormat(&x, "    <body name=\"syringe\" pos=\"%g %g %g\">\n      <freejoint/>\n",
                        kObjectNominal[0][0], kObjectNominal[0][1], kObjHalf);
  AppendBodyBox(origin, unit, grip, kGripMass, &x);
  AppendBarrel(c.opening_radius_mm() * 1e-3, c.chamfer_mm() * 1e-3, &x);
  absl::StrAppendFormat(&x, "    </body>\n    <body name=\"needle\" pos=\"%g %g %g\">\n",
                        kObjectNominal[1][0], kObjectNominal[1][1], kObjHalf);
  x += "      <freejoint/>\n";
  AppendBodyBox(origin, unit, grip, kGripMass, &x);
  absl::StrAppendFormat(&x,
                        "      <geom class=\"object\" type=\"capsule\" fromto=\"%g 0 0 %g 0 0\" "
                        "size=\"%g\" mass=\"%g\"/>\n    </body>\n",
                        -kGripHalfLen, -kGripHalfLen - kShaftLen, c.tip_radius_mm() * 1e-3,
                        kShaftMass);
  x += "  </worldbody>\n  <actuator>\n";
  for (int a = 0; a < kNumArms; ++a) {
    CapsuleArmSpec s;
    s.prefix = kPrefix[a];
    AppendCapsuleArmActuators(s, &x);
  }
  x += "  </actuator>\n</mujoco>\n";
  return x;
}

}  // namespace

// ---------------------------------------------------------------------------
// Task.

BimanualInsertionTask::BimanualInsertionTask(const v1::TaskConfig& config, MjModelPtr model,
                                             int substeps)
    : config_(config), model_(std::move(model)) {
  const v1::BimanualInsertionConfig& c = config.bimanual_insertion();
  spec_.name = "bimanual_insertion";
  spec_.obs_dim = kObsDim;
  AppendCapsuleArmObsKeys("robot0", &spec_.obs_keys);
  AppendCapsuleArmObsKeys("robot1", &spec_.obs_keys);
  spec_.obs_keys.insert(spec_.obs_keys.end(),
                        {{"objects_pose", 14}, {"mouth_pos", 3}, {"tip_pos", 3}});
  spec_.action_dim = kActionDim;
  spec_.horizon = 16;
  SetTaskFacts(config, &spec_);  // name, stage count, episode limit
  spec_.substeps = substeps;
  spec_.control_dt = kSubsteps * kTimestep;
  const mjModel* m = model_.get();
  for (int a = 0; a < kNumArms; ++a) {
    arm_ids_[a] = FindCapsuleArm(m, kPrefix[a]);
    limits_[a].max_step = c.max_step_mm() * 1e-3;
    limits_[a].max_rot = c.max_rotation_deg() * M_PI / 180.0;
    for (int i = 0; i < 3; ++i) {
      limits_[a].target_lo[i] = kTargetLo[a][i];
      limits_[a].target_hi[i] = kTargetHi[a][i];
    }
    finger_body_[a][0] = RequireId(m, mjOBJ_BODY, (std::string(kPrefix[a]) + "finger_l").c_str());
    finger_body_[a][1] = RequireId(m, mjOBJ_BODY, (std::string(kPrefix[a]) + "finger_r").c_str());
  }
  object_body_[0] = RequireId(m, mjOBJ_BODY, "syringe");
  object_body_[1] = RequireId(m, mjOBJ_BODY, "needle");
  for (int k = 0; k < kNumArms; ++k) {
    object_qpos_[k] = m->jnt_qposadr[m->body_jntadr[object_body_[k]]];
  }
  opening_ = c.opening_radius_mm() * 1e-3;
  tip_radius_ = c.tip_radius_mm() * 1e-3;
  jitter_ = c.randomization_mm() * 1e-3;
  yaw_range_ = c.object_yaw_deg() * M_PI / 180.0;
  insert_depth_ = c.insert_depth_mm() * 1e-3;
  align_tol_ = c.align_tolerance_mm() * 1e-3;
  chamfer_ = c.chamfer_mm() * 1e-3;
  meet_yaw_ = c.meet_yaw_deg() * M_PI / 180.0;
  meet_pitch_ = c.meet_pitch_deg() * M_PI / 180.0;
}

// ---------------------------------------------------------------------------
// Environment.

BimanualInsertionEnv::BimanualInsertionEnv(const BimanualInsertionTask* task)
    : task_(task),
      d_(mj_makeData(task->model())),
      arms_{CapsuleArmController(task->model(), task->arm_ids(0), task->limits(0)),
            CapsuleArmController(task->model(), task->arm_ids(1), task->limits(1))} {}

void BimanualInsertionEnv::Reset(Rng* rng) {
  const mjModel* m = task_->model();
  mjData* d = d_.get();
  mj_resetData(m, d);
  auto jitter = [&] { return (2 * rng->Uniform() - 1) * task_->jitter(); };
  for (int k = 0; k < kNumArms; ++k) {
    mjtNum* q = d->qpos + task_->object_qpos(k);
    q[0] = kObjectNominal[k][0] + jitter();
    q[1] = kObjectNominal[k][1] + jitter();
    q[2] = kObjHalf;
    const double yaw = (2 * rng->Uniform() - 1) * task_->yaw_range();
    q[3] = std::cos(yaw / 2);
    q[4] = 0.0;
    q[5] = 0.0;
    q[6] = std::sin(yaw / 2);
  }
  for (int a = 0; a < kNumArms; ++a) {
    double u[kCapsuleArmJoints];
    for (double& v : u) v = rng->Uniform();
    arms_[a].SetHomePosture(u, d);
  }
  mj_forward(m, d);
  for (auto& arm : arms_) arm.Hold(d);
  stages_ = 0;
}

bool BimanualInsertionEnv::Held(int k) const {
  if (object_pos(k)[2] < kLiftZ) return false;
  const mjModel* m = task_->model();
  const int obj = task_->object_body(k);
  bool touch[2] = {false, false};
  for (int c = 0; c < d_->ncon; ++c) {
    const int b1 = m->geom_bodyid[d_->contact[c].geom1], b2 = m->geom_bodyid[d_->contact[c].geom2];
    for (int i = 0; i < 2; ++i) {
      const int f = task_->finger_body(k, i);
      if ((b1 == obj && b2 == f) || (b1 == f && b2 == obj)) touch[i] = true;
    }
  }
  return touch[0] && touch[1];
}

// Forced inline into Control, as it was when the class had internal linkage.
[[gnu::always_inline]] inline bool BimanualInsertionEnv::StageReached(int stage) const {
  if (stage == 0) return Held(0) && Held(1);
  const TipInBore t = tip_in_bore();
  if (stage == 1) {
    return t.radial <= task_->align_tol() && t.axial <= kAlignAxialMax && t.axial >= -kBoreLen &&
           t.angle <= kAlignAngle;
  }
  return t.axial <= -task_->insert_depth() && t.radial < task_->opening();
}

void BimanualInsertionEnv::Observe(float* obs) const {
  for (int a = 0; a < kNumArms; ++a) arms_[a].Observe(d_.get(), obs + a * kCapsuleArmObsDim);
  int o = kNumArms * kCapsuleArmObsDim;
  auto put = [&](double v) { obs[o++] = static_cast<float>(v); };
  for (int k = 0; k < kNumArms; ++k) {
    for (double v : object_pos(k)) put(v);
    for (double v : object_quat(k)) put(v);
  }
  for (double v : mouth()) put(v);
  for (double v : tip()) put(v);
}

void BimanualInsertionEnv::Control(const float* action) {
  const mjModel* m = task_->model();
  mjData* d = d_.get();
  for (int a = 0; a < kNumArms; ++a) arms_[a].Command(action + a * kCapsuleArmActionDim, d);
  // The controllers run at the physics rate: mj_step1 computes kinematics,
  // the mass matrix factor and qfrc_bias for the current state, then the
  // torques are set and mj_step2 integrates.
  for (int s = 0; s < task_->spec().substeps; ++s) {
    mj_step1(m, d);
    for (auto& arm : arms_) arm.ApplyTorques(d);
    mj_step2(m, d);
  }
  // Positions after the last integration (mj_step2 leaves them stale); the
  // contacts are those of the last substep.
  mj_kinematics(m, d);
  mj_comPos(m, d);
  for (auto& arm : arms_) arm.Refresh(d);
  while (stages_ < kNumStages && StageReached(stages_)) ++stages_;
}

}  // namespace bimanual_insertion_internal

absl::StatusOr<std::unique_ptr<Task>> MakeBimanualInsertion(const v1::TaskConfig& config) {
  using bimanual_insertion_internal::BimanualInsertionTask;
  using bimanual_insertion_internal::BuildXml;
  using bimanual_insertion_internal::kSubsteps;
  using bimanual_insertion_internal::kTimestep;
  const v1::BimanualInsertionConfig& c = config.bimanual_insertion();
  auto bad = [](const std::string& m) {
    return absl::InvalidArgumentError(absl::StrCat("bimanual_insertion: ", m));
  };
  // The barrel's walls stay at least 4 mm thick.
  if (!(c.opening_radius_mm() >= 1.0 && c.opening_radius_mm() <= 6.0)) {
    return bad(absl::StrCat("opening_radius_mm must be in [1, 6] millimetres, got ",
                            c.opening_radius_mm()));
  }
  const bool tip_ok = c.allow_interference()
                          ? c.tip_radius_mm() >= 0.5 && c.tip_radius_mm() <= 8.0
                          : c.tip_radius_mm() >= 0.5 && c.tip_radius_mm() < c.opening_radius_mm();
  if (!tip_ok) {
    return bad(absl::StrCat("tip_radius_mm must be in [0.5, opening_radius_mm) millimetres",
                            c.allow_interference() ? " (with allow_interference: [0.5, 8])" : "",
                            ", got ", c.tip_radius_mm()));
  }
  if (!(c.chamfer_mm() >= 0.0 && c.chamfer_mm() <= 3.0)) {
    return bad(absl::StrCat("chamfer_mm must be in [0, 3], got ", c.chamfer_mm()));
  }
  if (!(c.randomization_mm() >= 0.0 && c.randomization_mm() <= 40.0)) {
    return bad(absl::StrCat("randomization_mm must be in [0, 40], got ", c.randomization_mm()));
  }
  if (!(c.object_yaw_deg() >= 0.0 && c.object_yaw_deg() <= 30.0)) {
    return bad(absl::StrCat("object_yaw_deg must be in [0, 30], got ", c.object_yaw_deg()));
  }
  if (!(c.max_step_mm() > 0.0 && c.max_step_mm() <= 20.0)) {
    return bad(absl::StrCat("max_step_mm must be in (0, 20], got ", c.max_step_mm()));
  }
  if (!(c.max_rotation_deg() > 0.0 && c.max_rotation_deg() <= 15.0)) {
    return bad(absl::StrCat("max_rotation_deg must be in (0, 15], got ", c.max_rotation_deg()));
  }
  // Deeper than the 35 mm bore is unreachable.
  if (!(c.insert_depth_mm() >= 2.0 && c.insert_depth_mm() <= 30.0)) {
    return bad(absl::StrCat("insert_depth_mm must be in [2, 30], got ", c.insert_depth_mm()));
  }
  if (!(c.align_tolerance_mm() > 0.0 && c.align_tolerance_mm() <= 10.0)) {
    return bad(absl::StrCat("align_tolerance_mm must be in (0, 10], got ", c.align_tolerance_mm()));
  }
  if (!(c.meet_yaw_deg() >= 0.0 && c.meet_yaw_deg() <= 45.0)) {
    return bad(absl::StrCat("meet_yaw_deg must be in [0, 45], got ", c.meet_yaw_deg()));
  }
  if (!(c.meet_pitch_deg() >= 0.0 && c.meet_pitch_deg() <= 30.0)) {
    return bad(absl::StrCat("meet_pitch_deg must be in [0, 30], got ", c.meet_pitch_deg()));
  }
  auto model = LoadModelFromXml("bimanual_insertion", BuildXml(c));
  if (!model.ok()) return model.status();
  auto substeps = ApplyPhysicsConfig("bimanual_insertion", config.physics(), kSubsteps * kTimestep,
                                     model->get());
  if (!substeps.ok()) return substeps.status();
  return std::unique_ptr<Task>(new BimanualInsertionTask(config, std::move(*model), *substeps));
}

}  // namespace dehp::actor
