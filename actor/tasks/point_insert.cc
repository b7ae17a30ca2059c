#include "actor/tasks/point_insert.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/mujoco_util.h"

namespace dehp::actor {
namespace {

constexpr double kPlateHalf = 0.20;     // plate extends this far around the hole
constexpr double kPlateThick = 0.020;   // = hole depth
constexpr double kInsertDepth = 0.015;  // success depth of the peg bottom
constexpr double kPegHalfHeight = 0.03;
constexpr double kPostHalf = 0.012;
constexpr double kPostHalfHeight = 0.125;
constexpr double kStartHalf = 0.12;         // start xy drawn from this square
constexpr double kMinStartHoleDist = 0.10;  // with an obstacle
constexpr double kLead = 0.012;             // servo target stays this close to the peg
constexpr double kDescentFraction = 0.25;   // of max_step during insertion
constexpr double kKpLateral = 20000.0, kKpVertical = 3000.0, kMass = 1.0;
constexpr int kSubsteps = 10;
constexpr double kTimestep = 0.002;
constexpr double kLo[3] = {-0.25, -0.25, -0.03};
constexpr double kHi[3] = {0.25, 0.25, 0.20};

std::string BuildXml(const v1::PointInsertConfig& c) {
  const double peg = c.peg_size_mm() * 1e-3;
  const double w = peg + c.clearance_mm() * 1e-3;  // hole width
  const double L = kPlateHalf, hz = kPlateThick / 2;
  std::string x;
  absl::StrAppendFormat(&x, R"(<mujoco model="point_insert">
  <option timestep="%g" gravity="0 0 0" integrator="implicit"/>
  <default><geom friction="0.3 0.005 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"/></default>
  <worldbody>
    <body name="plate" mocap="true" pos="0 0 0">
      <geom type="box" contype="2" conaffinity="1" pos="%g 0 %g" size="%g %g %g"/>
      <geom type="box" contype="2" conaffinity="1" pos="%g 0 %g" size="%g %g %g"/>
      <geom type="box" contype="2" conaffinity="1" pos="0 %g %g" size="%g %g %g"/>
      <geom type="box" contype="2" conaffinity="1" pos="0 %g %g" size="%g %g %g"/>
      <geom type="box" contype="2" conaffinity="1" pos="0 0 %g" size="%g %g 0.005"/>
    </body>
)",
                        kTimestep,
                        // left / right walls: x beyond +-w/2
                        -(L + w / 2) / 2, -hz, (L - w / 2) / 2, L, hz,  //
                        (L + w / 2) / 2, -hz, (L - w / 2) / 2, L, hz,   //
                        // front / back walls between them
                        -(L + w / 2) / 2, -hz, w / 2, (L - w / 2) / 2, hz,  //
                        (L + w / 2) / 2, -hz, w / 2, (L - w / 2) / 2, hz,   //
                        -kPlateThick - 0.005, L, L);
  if (c.obstacle()) {
    absl::StrAppendFormat(&x, R"(    <body name="post" mocap="true" pos="0 0 0">
      <geom type="box" contype="2" conaffinity="1" pos="0 0 %g" size="%g %g %g"/>
    </body>
)",
                          kPostHalfHeight, kPostHalf, kPostHalf, kPostHalfHeight);
  }
  const double dl = 2 * std::sqrt(kKpLateral * kMass), dv = 2 * std::sqrt(kKpVertical * kMass);
  absl::StrAppendFormat(&x, R"(    <body name="carrier">
      <inertial pos="0 0 0" mass="%g" diaginertia="0.01 0.01 0.01"/>
      <joint name="x" type="slide" axis="1 0 0" limited="true" range="%g %g" damping="%g"/>
      <joint name="y" type="slide" axis="0 1 0" limited="true" range="%g %g" damping="%g"/>
      <joint name="z" type="slide" axis="0 0 1" limited="true" range="%g %g" damping="%g"/>
      <geom name="peg" type="box" contype="1" conaffinity="1" mass="0" pos="0 0 %g" size="%g %g %g"/>
    </body>
  </worldbody>
  <actuator>
    <position joint="x" kp="%g"/>
    <position joint="y" kp="%g"/>
    <position joint="z" kp="%g"/>
  </actuator>
</mujoco>
)",
                        kMass, kLo[0], kHi[0], dl, kLo[1], kHi[1], dl, kLo[2], kHi[2], dv,
                        kPegHalfHeight, peg / 2, peg / 2, kPegHalfHeight, kKpLateral, kKpLateral,
                        kKpVertical);
  return x;
}

class PointInsertTask;

class PointInsertEnv : public TaskEnv {
 public:
  explicit PointInsertEnv(const PointInsertTask* task);
  void Reset(Rng* rng) override;
  void Observe(float* obs) const override;
  void Control(const float* action) override;
  int StagesDone() const override { return inserted_ ? 1 : 0; }
  bool Failed() const override { return struck_rim_; }
  const mjData* data() const override { return d_.get(); }

  // Privileged state for the expert and tests.
  std::array<double, 3> pos() const { return {d_->qpos[0], d_->qpos[1], d_->qpos[2]}; }
  const std::array<double, 3>& target() const { return target_; }
  const std::array<double, 2>& hole() const { return hole_; }
  const std::array<double, 2>& post() const { return post_; }
  std::array<double, 3> start() const { return start_; }

 private:
  const PointInsertTask* task_;
  MjDataPtr d_;
  std::array<double, 3> target_{};
  std::array<double, 3> start_{};
  std::array<double, 2> hole_{};
  std::array<double, 2> post_{};
  std::array<double, 2> hole_start_{};
  Rng drift_rng_{0};  // seeded from the env stream at every reset
  double jump_angle_ = 0.0;
  bool jumped_ = false;
  bool inserted_ = false;
  bool struck_rim_ = false;
};

class PointInsertExpert : public Expert {
 public:
  explicit PointInsertExpert(const PointInsertTask* task) : task_(task) {}
  void Reset(const TaskEnv& env, Rng* rng) override;
  void Act(const TaskEnv& env, float* action) override;

 private:
  const PointInsertTask* task_;
  int phase_ = 0;  // 0 detour, 1 above hole, 2 hover-align, 3 insert
  std::array<double, 3> detour_{};
  double travel_z_ = 0.04;
};

class PointInsertTask : public Task {
 public:
  PointInsertTask(const v1::TaskConfig& config, MjModelPtr model)
      : config_(config), model_(std::move(model)) {
    spec_.name = "point_insert";
    spec_.obs_dim = 13;
    spec_.obs_keys = {
        {"point_pos", 3}, {"point_vel", 3}, {"target_error", 3}, {"hole_xy", 2}, {"post_xy", 2}};
    spec_.action_dim = 3;
    spec_.horizon = config.point_insert().horizon();
    SetTaskFacts(config, &spec_);  // name, stage count, episode limit
    spec_.substeps = kSubsteps;
    spec_.control_dt = kSubsteps * kTimestep;
    const v1::PointInsertConfig& c = config.point_insert();
    hole_width_ = (c.peg_size_mm() + c.clearance_mm()) * 1e-3;
    max_step_ = c.max_step_mm() * 1e-3;
    plate_body_ = RequireId(model_.get(), mjOBJ_BODY, "plate");
    post_body_ = c.obstacle() ? RequireId(model_.get(), mjOBJ_BODY, "post") : -1;
  }
  const TaskSpec& spec() const override { return spec_; }
  const mjModel* model() const override { return model_.get(); }
  const v1::TaskConfig& config() const override { return config_; }
  std::unique_ptr<TaskEnv> NewEnv() const override {
    return std::make_unique<PointInsertEnv>(this);
  }
  std::unique_ptr<Expert> NewExpert() const override {
    return std::make_unique<PointInsertExpert>(this);
  }

  double hole_width() const { return hole_width_; }
  double max_step() const { return max_step_; }
  bool obstacle() const { return post_body_ >= 0; }
  int plate_mocap() const { return model_->body_mocapid[plate_body_]; }
  int post_mocap() const { return post_body_ >= 0 ? model_->body_mocapid[post_body_] : -1; }
  double hole_range() const { return config_.point_insert().hole_range_mm() * 1e-3; }
  double hole_drift() const { return config_.point_insert().hole_drift_mm() * 1e-3; }
  double hole_jump() const { return config_.point_insert().hole_jump_mm() * 1e-3; }
  bool feedback_descent() const { return config_.point_insert().feedback_descent(); }
  double hole_jump_radius() const { return config_.point_insert().hole_jump_radius_mm() * 1e-3; }
  bool fail_on_rim_contact() const { return config_.point_insert().fail_on_rim_contact(); }
  double peg_half() const { return config_.point_insert().peg_size_mm() * 0.5e-3; }
  double rim_tolerance() const { return config_.point_insert().rim_tolerance_mm() * 1e-3; }

 private:
  v1::TaskConfig config_;
  MjModelPtr model_;
  TaskSpec spec_;
  double hole_width_ = 0, max_step_ = 0;
  int plate_body_ = -1, post_body_ = -1;
};

PointInsertEnv::PointInsertEnv(const PointInsertTask* task)
    : task_(task), d_(mj_makeData(task->model())) {}

void PointInsertEnv::Reset(Rng* rng) {
  const mjModel* m = task_->model();
  mj_resetData(m, d_.get());
  const double r = task_->hole_range();
  hole_ = {(2 * rng->Uniform() - 1) * r, (2 * rng->Uniform() - 1) * r};
  hole_start_ = hole_;
  drift_rng_ = Rng(rng->NextU64(), 0);
  // Drawn only when the jump is on, so that other configs keep their streams.
  if (task_->hole_jump() > 0.0) jump_angle_ = 2 * M_PI * rng->Uniform();
  jumped_ = false;
  for (;;) {
    start_ = {(2 * rng->Uniform() - 1) * kStartHalf, (2 * rng->Uniform() - 1) * kStartHalf,
              0.05 + 0.04 * rng->Uniform()};
    const double dist = std::hypot(start_[0] - hole_[0], start_[1] - hole_[1]);
    if (!task_->obstacle() || dist >= kMinStartHoleDist) break;
  }
  const int pm = task_->plate_mocap();
  d_->mocap_pos[3 * pm + 0] = hole_[0];
  d_->mocap_pos[3 * pm + 1] = hole_[1];
  d_->mocap_pos[3 * pm + 2] = 0.0;
  post_ = {0.0, 0.0};
  if (task_->obstacle()) {
    post_ = {(start_[0] + hole_[0]) / 2, (start_[1] + hole_[1]) / 2};
    const int qm = task_->post_mocap();
    d_->mocap_pos[3 * qm + 0] = post_[0];
    d_->mocap_pos[3 * qm + 1] = post_[1];
    d_->mocap_pos[3 * qm + 2] = 0.0;
  }
  for (int i = 0; i < 3; ++i) {
    d_->qpos[i] = start_[i];
    target_[i] = start_[i];
    d_->ctrl[i] = start_[i];
  }
  inserted_ = false;
  struck_rim_ = false;
  mj_forward(m, d_.get());
}

void PointInsertEnv::Observe(float* obs) const {
  for (int i = 0; i < 3; ++i) {
    obs[i] = static_cast<float>(d_->qpos[i]);
    obs[3 + i] = static_cast<float>(d_->qvel[i]);
    obs[6 + i] = static_cast<float>(target_[i] - d_->qpos[i]);
  }
  obs[9] = static_cast<float>(hole_[0]);
  obs[10] = static_cast<float>(hole_[1]);
  obs[11] = static_cast<float>(post_[0]);
  obs[12] = static_cast<float>(post_[1]);
}

void PointInsertEnv::Control(const float* action) {
  const mjModel* m = task_->model();
  if (task_->hole_drift() > 0.0) {
    constexpr double kMaxWander = 0.006;
    for (int i = 0; i < 2; ++i) {
      hole_[i] = std::clamp(hole_[i] + task_->hole_drift() * drift_rng_.Normal(),
                            hole_start_[i] - kMaxWander, hole_start_[i] + kMaxWander);
      d_->mocap_pos[3 * task_->plate_mocap() + i] = hole_[i];
    }
  }
  if (task_->hole_jump() > 0.0 && !jumped_ &&
      std::hypot(d_->qpos[0] - hole_[0], d_->qpos[1] - hole_[1]) < task_->hole_jump_radius()) {
    jumped_ = true;
    hole_[0] += task_->hole_jump() * std::cos(jump_angle_);
    hole_[1] += task_->hole_jump() * std::sin(jump_angle_);
    for (int i = 0; i < 2; ++i) d_->mocap_pos[3 * task_->plate_mocap() + i] = hole_[i];
  }
  for (int i = 0; i < 3; ++i) {
    double t = target_[i] + action[i] * task_->max_step();
    t = std::clamp(t, d_->qpos[i] - kLead, d_->qpos[i] + kLead);
    target_[i] = std::clamp(t, kLo[i], kHi[i]);
    d_->ctrl[i] = target_[i];
  }
  for (int s = 0; s < kSubsteps; ++s) mj_step(m, d_.get());
  const double half = task_->hole_width() / 2;
  if (task_->fail_on_rim_contact() && !inserted_) {
    // The peg's bottom face at the plate's top while not fully inside the
    // hole's footprint means it is resting on (or pushing into) the rim.
    const double slack = half - task_->peg_half() + task_->rim_tolerance();
    const double ex = std::abs(d_->qpos[0] - hole_[0]), ey = std::abs(d_->qpos[1] - hole_[1]);
    if (d_->qpos[2] < 0.0005 && (ex > slack || ey > slack)) struck_rim_ = true;
  }
  if (!inserted_ && d_->qpos[2] < -kInsertDepth && std::abs(d_->qpos[0] - hole_[0]) < half &&
      std::abs(d_->qpos[1] - hole_[1]) < half) {
    inserted_ = true;
  }
}

void PointInsertExpert::Reset(const TaskEnv& env, Rng* rng) {
  const auto& e = static_cast<const PointInsertEnv&>(env);
  travel_z_ = 0.03 + 0.03 * rng->Uniform();
  phase_ = 1;
  if (task_->obstacle()) {
    // Pass the post on a random side, 45-60 mm from its centre.
    const auto s = e.start();
    const auto h = e.hole();
    double dx = h[0] - s[0], dy = h[1] - s[1];
    const double n = std::hypot(dx, dy);
    dx /= n;
    dy /= n;
    const double side = rng->Uniform() < 0.5 ? -1.0 : 1.0;
    const double offset = 0.045 + 0.015 * rng->Uniform();
    detour_ = {e.post()[0] - side * dy * offset, e.post()[1] + side * dx * offset, travel_z_};
    phase_ = 0;
  }
}

void PointInsertExpert::Act(const TaskEnv& env, float* action) {
  const auto& e = static_cast<const PointInsertEnv&>(env);
  const auto p = e.pos();
  const auto& tgt = e.target();
  const auto h = e.hole();
  // Hover 20 mm above the plate, then descend slowly (a quarter of max_step,
  // 2 mm per step by default) while
  // staying centred: the precision phase lasts about ten control steps.
  constexpr double kHover = 0.020;
  constexpr double kDescendWithin = 0.0008, kClimbBeyond = 0.002;  // feedback_descent, m
  std::array<double, 3> goal{};
  bool descending = phase_ == 3;
  switch (phase_) {
    case 0:
      goal = detour_;
      if (std::hypot(p[0] - goal[0], p[1] - goal[1]) < 0.012) phase_ = 1;
      break;
    case 1:
      goal = {h[0], h[1], travel_z_};
      if (std::hypot(p[0] - h[0], p[1] - h[1]) < 0.004) phase_ = 2;
      break;
    case 2:
      goal = {h[0], h[1], kHover};
      if (task_->feedback_descent()) {
        // A memoryless law of the current state: descend while centred,
        // hold when a little off, climb back toward the hover height when
        // further off; once below the plate's top, keep going down.
        const double err = std::hypot(p[0] - h[0], p[1] - h[1]);
        if (p[2] < 0.001 || err < kDescendWithin) {
          goal[2] = -0.019;
          descending = true;
        } else if (err < kClimbBeyond) {
          goal[2] = tgt[2];
        }
      } else if (std::hypot(p[0] - h[0], p[1] - h[1]) < 0.0004 && std::abs(p[2] - kHover) < 0.003) {
        phase_ = 3;
      }
      break;
    default:
      goal = {h[0], h[1], -0.019};
      break;
  }
  // Steer the servo target toward the goal; in the detour phase also keep
  // moving toward the hole so the path bends around the post smoothly.
  for (int i = 0; i < 3; ++i) {
    const double err = goal[i] - tgt[i];
    const double limit = (descending && i == 2) ? kDescentFraction : 1.0;
    action[i] = static_cast<float>(std::clamp(err / task_->max_step(), -limit, limit));
  }
}

}  // namespace

absl::StatusOr<std::unique_ptr<Task>> MakePointInsert(const v1::TaskConfig& config) {
  const v1::PointInsertConfig& c = config.point_insert();
  auto bad = [](const std::string& m) {
    return absl::InvalidArgumentError(absl::StrCat("point_insert: ", m));
  };
  if (config.has_physics()) return bad("physics settings apply to the arm tasks only");
  if (!(c.peg_size_mm() >= 5.0 && c.peg_size_mm() <= 50.0)) {
    return bad(absl::StrCat("peg_size_mm must be in [5, 50], got ", c.peg_size_mm()));
  }
  if (!(c.clearance_mm() <= 20.0) ||
      !(c.allow_interference() ? c.clearance_mm() > -5.0 : c.clearance_mm() > 0.0)) {
    return bad(absl::StrCat("clearance_mm must be in (0, 20] millimetres, got ", c.clearance_mm(),
                            c.allow_interference() ? " (with allow_interference: (-5, 20])" : ""));
  }
  if (!(c.hole_range_mm() >= 0.0 && c.hole_range_mm() <= 80.0)) {
    return bad(absl::StrCat("hole_range_mm must be in [0, 80], got ", c.hole_range_mm()));
  }
  if (!(c.max_step_mm() > 0.0 && c.max_step_mm() <= 12.0)) {
    return bad(absl::StrCat("max_step_mm must be in (0, 12], got ", c.max_step_mm()));
  }
  if (!(c.rim_tolerance_mm() >= 0.0 && c.rim_tolerance_mm() <= 20.0)) {
    return bad(absl::StrCat("rim_tolerance_mm must be in [0, 20], got ", c.rim_tolerance_mm()));
  }
  if (!(c.hole_drift_mm() >= 0.0 && c.hole_drift_mm() <= 3.0)) {
    return bad(absl::StrCat("hole_drift_mm must be in [0, 3], got ", c.hole_drift_mm()));
  }
  if (!(c.hole_jump_mm() >= 0.0 && c.hole_jump_mm() <= 20.0)) {
    return bad(absl::StrCat("hole_jump_mm must be in [0, 20], got ", c.hole_jump_mm()));
  }
  if (!(c.hole_jump_radius_mm() > 0.0 && c.hole_jump_radius_mm() <= 100.0)) {
    return bad(
        absl::StrCat("hole_jump_radius_mm must be in (0, 100], got ", c.hole_jump_radius_mm()));
  }
  if (!(c.horizon() >= 2 && c.horizon() <= 32)) {
    return bad(absl::StrCat("horizon must be in [2, 32] actions, got ", c.horizon()));
  }
  auto model = LoadModelFromXml("point_insert", BuildXml(c));
  if (!model.ok()) return model.status();
  return std::unique_ptr<Task>(new PointInsertTask(config, std::move(*model)));
}

}  // namespace dehp::actor
