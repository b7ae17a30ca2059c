#include "actor/tasks/bimanual_insertion.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/mujoco_util.h"
#include "actor/tasks/arm_util.h"
#include "common/dehp/task_setup.h"

namespace dehp::actor {
namespace {

constexpr int kNumArms = 2;  // 0: syringe arm, 1: needle arm (also the object index)
constexpr int kNumStages = 3;
constexpr int kObsDim = kNumArms * kCapsuleArmObsDim + 2 * 7 + 2 * 3;
constexpr int kActionDim = kNumArms * kCapsuleArmActionDim;
constexpr double kTimestep = 0.002;
constexpr int kSubsteps = 20;  // 25 Hz control

// Geometry, metres. Both objects have a square 24 x 24 mm section and lie
// along their local x axis.
constexpr double kObjHalf = 0.012;
constexpr double kGripHalfLen = 0.030;               // grip box / handle half length
constexpr double kBoreLen = 0.035;                   // mouth to bore bottom
constexpr double kMouthX = kGripHalfLen + kBoreLen;  // syringe frame
constexpr double kShaftLen = 0.040;                  // needle capsule's straight part
constexpr double kGripMass = 0.040, kBarrelMass = 0.012, kShaftMass = 0.003;  // kg
constexpr double kLiftZ = 0.05;                      // stage 1: object centre height
constexpr double kAlignAxialMax = 0.020;             // stage 2: tip at most this far out
constexpr double kAlignAngle = 10.0 * M_PI / 180.0;  // stage 2: axes within this

constexpr double kBase[kNumArms][3] = {{0.0, 0.0, 0.0}, {1.1, 0.0, M_PI}};  // x, y, yaw
constexpr double kObjectNominal[kNumArms][2] = {{0.40, 0.12}, {0.70, -0.12}};
constexpr double kTargetLo[kNumArms][3] = {{0.15, -0.40, 0.02}, {0.30, -0.40, 0.02}};
constexpr double kTargetHi[kNumArms][3] = {{0.80, 0.40, 0.45}, {0.95, 0.40, 0.45}};
const char* const kPrefix[kNumArms] = {"syringe_arm_", "needle_arm_"};

// Collision bits: static 1, objects 2, syringe arm 4, needle arm 8. Each arm
// collides with the table, the objects and the other arm, not itself.
constexpr int kArmContype[kNumArms] = {4, 8};
constexpr int kArmConaffinity[kNumArms] = {1, 1 | 4};

Vec3 Add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 Scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double Norm(const Vec3& a) { return std::sqrt(Dot(a, a)); }

// Wraps an angle to [-pi/2, pi/2]: the gripper looks the same every 180°.
double WrapHalf(double a) { return a - M_PI * std::round(a / M_PI); }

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
  bool StageReached(int stage) const;

  const BimanualInsertionTask* task_;
  MjDataPtr d_;
  std::array<CapsuleArmController, kNumArms> arms_;
  int stages_ = 0;
};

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
  Vec3 meet_{};             // where the syringe arm holds the mouth, m
  double standoff_ = 0;     // tip in front of the mouth before pushing, m
  Vec3 hold_tgt_{};         // syringe-arm target while it holds the mouth still
  Vec3 insert_tgt_{};       // needle-arm target (lateral part) while pushing
  double insert_best_ = 0;  // deepest tip axial position so far in this push, m
  int insert_stall_ = 0;    // control steps since it last got 0.5 mm deeper
};

class BimanualInsertionTask : public Task {
 public:
  BimanualInsertionTask(const v1::TaskConfig& config, MjModelPtr model, int substeps)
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
    // Name, stage count and episode limit: one source for every process
    // (MakeTask has checked the name and max_steps).
    const TaskFacts facts = *TaskFactsFor(config);
    spec_.max_steps = facts.max_steps;
    spec_.num_stages = facts.num_stages;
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
  }
  const TaskSpec& spec() const override { return spec_; }
  const mjModel* model() const override { return model_.get(); }
  const v1::TaskConfig& config() const override { return config_; }
  std::unique_ptr<TaskEnv> NewEnv() const override {
    return std::make_unique<BimanualInsertionEnv>(this);
  }
  std::unique_ptr<Expert> NewExpert() const override {
    return std::make_unique<BimanualInsertionExpert>(this);
  }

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

 private:
  v1::TaskConfig config_;
  MjModelPtr model_;
  TaskSpec spec_;
  std::array<CapsuleArmIds, kNumArms> arm_ids_{};
  std::array<CapsuleArmLimits, kNumArms> limits_{};
  int finger_body_[kNumArms][2] = {{0}}, object_body_[kNumArms] = {0}, object_qpos_[kNumArms] = {0};
  double opening_ = 0, tip_radius_ = 0, jitter_ = 0, yaw_range_ = 0, insert_depth_ = 0,
         align_tol_ = 0, chamfer_ = 0;
};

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

Vec3 BimanualInsertionEnv::object_pos(int k) const {
  const mjtNum* q = d_->qpos + task_->object_qpos(k);
  return {q[0], q[1], q[2]};
}

Quat BimanualInsertionEnv::object_quat(int k) const {
  const mjtNum* q = d_->qpos + task_->object_qpos(k) + 3;
  const double s = q[0] < 0 ? -1.0 : 1.0;  // q and -q are the same rotation
  return {s * q[0], s * q[1], s * q[2], s * q[3]};
}

Vec3 BimanualInsertionEnv::object_axis(int k) const {
  const Quat q = object_quat(k);
  const mjtNum x[3] = {1, 0, 0};
  Vec3 u;
  mju_rotVecQuat(u.data(), x, q.data());
  return u;
}

Vec3 BimanualInsertionEnv::mouth() const {
  return Add(object_pos(0), Scale(object_axis(0), kMouthX));
}

Vec3 BimanualInsertionEnv::tip() const {
  return Add(object_pos(1),
             Scale(object_axis(1), -(kGripHalfLen + kShaftLen + task_->tip_radius())));
}

TipInBore BimanualInsertionEnv::tip_in_bore() const {
  const Vec3 u = object_axis(0), v = Sub(tip(), mouth());
  TipInBore t;
  t.axial = Dot(v, u);
  t.radial = Norm(Sub(v, Scale(u, t.axial)));
  t.angle = AngleBetween(Scale(object_axis(1), -1.0), Scale(u, -1.0));
  return t;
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

bool BimanualInsertionEnv::StageReached(int stage) const {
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

// ---------------------------------------------------------------------------
// Scripted expert.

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
    want = AxisAligningHandQuat(u, {1, 0, 0}, ee.quat);
    const bool dropped = Norm(Sub(e.object_pos(0), ee.pos)) > 0.03;
    if (s.phase == Phase::kCarry) {
      // Carry the mouth to the meeting point, the bore's axis onto +x.
      step = Sub(Add(meet_, Sub(ee.pos, mouth)), arm.target_pos());
      const double speed = Norm(ee.linvel);
      if (Norm(Sub(mouth, meet_)) < 0.004 && AngleBetween(u, {1, 0, 0}) < 0.03 && speed < 0.03) {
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
        want = AxisAligningHandQuat(needle_dir, {-1, 0, 0}, ee.quat);
        const Vec3 stage = Add(meet_, {0.05, 0, 0});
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

absl::StatusOr<std::unique_ptr<Task>> MakeBimanualInsertion(const v1::TaskConfig& config) {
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
  auto model = LoadModelFromXml("bimanual_insertion", BuildXml(c));
  if (!model.ok()) return model.status();
  auto substeps = ApplyPhysicsConfig("bimanual_insertion", config.physics(), kSubsteps * kTimestep,
                                     model->get());
  if (!substeps.ok()) return substeps.status();
  return std::unique_ptr<Task>(new BimanualInsertionTask(config, std::move(*model), *substeps));
}

}  // namespace dehp::actor
