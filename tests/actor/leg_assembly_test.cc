// leg_assembly's own promises (actor/tasks/leg_assembly.h): its spec, its
// config checks, the 6-D rotation action, a leg wider than the key that never
// goes in, and the thread: turning drives the insert down by its pitch, and
// pushing alone does not turn it. The contract every task keeps (expert
// success, determinism, latching) is in task_contract_test.cc.
#include "actor/tasks/leg_assembly.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/task.h"
#include "common/rng.h"
#include "common/text_config.h"
#include "mujoco/mujoco.h"
#include "tests/actor/task_test_util.h"

namespace dehp::actor {
namespace {

using testing::ExpertEpisode;
using testing::MustMakeTask;
using testing::RunExpert;

// Observation layout as documented in leg_assembly.h.
constexpr int kLegObs = 22;     // centre (3), quaternion (4)
constexpr int kInsertObs = 36;  // recess floor centre (3), quaternion (4)
constexpr double kLegHalfLen = 0.050, kKeyDepth = 0.015;

v1::TaskConfig Config(const std::string& text) {
  v1::TaskConfig config;
  EXPECT_TRUE(ParseTextConfig("name: 'leg_assembly' " + text, "test", &config).ok());
  return config;
}

// The leg's bottom face centre relative to the recess floor's centre, from
// obs: height above it and horizontal distance from the insert's axis.
struct Bottom {
  double above, radial;
};
Bottom LegBottom(const std::vector<float>& obs) {
  const float* q = &obs[kLegObs + 3];
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  // Third column of the rotation matrix: the leg's axis in the world.
  const double u[3] = {2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)};
  double v[3];
  for (int i = 0; i < 3; ++i) v[i] = obs[kLegObs + i] - kLegHalfLen * u[i] - obs[kInsertObs + i];
  return {v[2], std::hypot(v[0], v[1])};
}

double JointQpos(const Task& task, const mjData* d, const char* joint) {
  const mjModel* m = task.model();
  const int j = mj_name2id(m, mjOBJ_JOINT, joint);
  EXPECT_GE(j, 0) << joint;
  return j >= 0 ? d->qpos[m->jnt_qposadr[j]] : 0.0;
}

TEST(LegAssemblyTest, SpecDescribesTheTask) {
  auto task = MustMakeTask(Config(""));
  ASSERT_NE(task, nullptr);
  const TaskSpec& s = task->spec();
  EXPECT_EQ(s.name, "leg_assembly");
  EXPECT_EQ(s.obs_dim, 43);
  EXPECT_EQ(s.action_dim, 10);
  EXPECT_EQ(s.horizon, 32);
  EXPECT_EQ(s.max_steps, 1100);
  EXPECT_EQ(s.num_stages, 3);
}

TEST(LegAssemblyTest, RefusesOutOfRangeSettingsNamingTheField) {
  struct Bad {
    const char* text;
    const char* field;
  };
  for (const Bad& b :
       {Bad{"key_clearance_mm: 0", "key_clearance_mm"},
        Bad{"key_clearance_mm: -1", "key_clearance_mm"}, Bad{"chamfer_mm: 4", "chamfer_mm"},
        Bad{"randomization_mm: 41", "randomization_mm"}, Bad{"leg_yaw_deg: -1", "leg_yaw_deg"},
        Bad{"table_yaw_deg: 31", "table_yaw_deg"}, Bad{"thread_pitch_mm: 0.5", "thread_pitch_mm"},
        Bad{"thread_friction_nm: 0", "thread_friction_nm"}, Bad{"turns: 0.1", "turns"},
        Bad{"max_step_mm: 0", "max_step_mm"}, Bad{"max_rotation_deg: 20", "max_rotation_deg"}}) {
    const absl::StatusOr<std::unique_ptr<Task>> task =
        MakeTask(Config(std::string("leg_assembly { ") + b.text + " }"));
    ASSERT_FALSE(task.ok()) << b.text;
    EXPECT_TRUE(absl::IsInvalidArgument(task.status())) << b.text;
    EXPECT_NE(std::string(task.status().message()).find(b.field), std::string::npos)
        << task.status();
  }
  EXPECT_TRUE(
      MakeTask(Config("leg_assembly { key_clearance_mm: -1 allow_interference: true }")).ok());
}

// The controller's target orientation, rebuilt from the observation: the
// hand's rotation (6-D columns) turned by the target rotation error.
void TargetQuat(const std::vector<float>& obs, mjtNum q[4]) {
  mjtNum c0[3] = {obs[3], obs[4], obs[5]}, c1[3] = {obs[6], obs[7], obs[8]}, c2[3];
  mju_cross(c2, c0, c1);
  const mjtNum mat[9] = {c0[0], c1[0], c2[0], c0[1], c1[1], c2[1], c0[2], c1[2], c2[2]};
  mjtNum hand[4], err[4];
  mju_mat2Quat(hand, mat);
  const mjtNum e[3] = {obs[19], obs[20], obs[21]};
  const mjtNum angle = mju_norm3(e);
  if (angle < 1e-12) {
    mju_copy4(q, hand);
    return;
  }
  const mjtNum axis[3] = {e[0] / angle, e[1] / angle, e[2] / angle};
  mju_axisAngle2Quat(err, axis, angle);
  mju_mulQuat(q, err, hand);
}

// World-frame axis-angle from a to b.
void Between(const mjtNum a[4], const mjtNum b[4], mjtNum v[3]) {
  mjtNum inv[4], d[4];
  mju_negQuat(inv, a);
  mju_mulQuat(d, b, inv);
  mju_quat2Vel(v, d, 1.0);
}

TEST(LegAssemblyTest, TheSixDRotationActionTurnsTheTargetByItsRotation) {
  auto task = MustMakeTask(Config(""));
  ASSERT_NE(task, nullptr);
  const double max_rot = 6.0 * M_PI / 180.0;
  struct Case {
    int axis;
    double angle;
  };
  for (const Case& c : {Case{2, 0.0}, Case{2, 0.05}, Case{2, -0.08}, Case{0, 0.06}, Case{1, -0.07},
                        Case{0, 0.03}}) {
    Env env(task.get(), 0.0);
    Rng rng(4);
    std::vector<float> obs(43), action(10, 0.0f);
    env.Reset(&rng, obs.data());
    mjtNum before[4], after[4], turned[3];
    TargetQuat(obs, before);
    // The rotation by `angle` about world axis c.axis, as its first two
    // columns minus the identity's, over max_rot.
    mjtNum axis[3] = {0, 0, 0}, q[4], r[9];
    axis[c.axis] = 1;
    mju_axisAngle2Quat(q, axis, c.angle);
    mju_quat2Mat(r, q);
    for (int i = 0; i < 3; ++i) {
      action[3 + i] = static_cast<float>((r[3 * i] - (i == 0)) / max_rot);
      action[6 + i] = static_cast<float>((r[3 * i + 1] - (i == 1)) / max_rot);
    }
    action[9] = -1.0f;
    env.Step(action.data(), &rng, obs.data());
    TargetQuat(obs, after);
    Between(before, after, turned);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(turned[i], i == c.axis ? c.angle : 0.0, 1e-4)
          << "axis " << c.axis << " angle " << c.angle << " component " << i;
    }
  }
}

TEST(LegAssemblyTest, ALegWiderThanTheKeyNeverGoesIn) {
  // 1 mm of interference; the chamfer (1.5 mm) lets its corners sit a little
  // below the mouth, never deeper.
  // At the default 2 ms and at the shipped configs' 4 ms.
  for (const char* physics : {"", "physics { timestep_ms: 4 }"}) {
    auto task = MustMakeTask(Config(
        std::string(physics) + " leg_assembly { key_clearance_mm: -1 allow_interference: true }"));
    ASSERT_NE(task, nullptr);
    for (int seed = 0; seed < 3; ++seed) {
      const ExpertEpisode e = RunExpert(*task, 0.0, Rng(7, seed), 500);
      double lowest = 1.0;  // over the insert (standing on the table it is 10 mm below)
      for (size_t t = 0; t < e.obs.size(); ++t) {
        EXPECT_LE(e.stages[t], 1) << "seed " << seed << " step " << t;
        const Bottom b = LegBottom(e.obs[t]);
        if (b.radial < 0.02) lowest = std::min(lowest, b.above);
      }
      EXPECT_LT(lowest, kKeyDepth + 0.005)
          << physics << " seed " << seed << ": the leg never reached the key";
      EXPECT_GT(lowest, kKeyDepth - 0.0015 - 0.0005) << physics << " seed " << seed;
      EXPECT_FALSE(e.success);
    }
  }
}

TEST(LegAssemblyTest, TurningDrivesTheInsertDownByItsPitch) {
  auto task = MustMakeTask(Config("leg_assembly { thread_pitch_mm: 5 turns: 1.5 }"));
  ASSERT_NE(task, nullptr);
  Env env(task.get(), 0.0);
  std::unique_ptr<Expert> expert = task->NewExpert();
  Rng rng(7, 3);
  std::vector<float> obs(43), action(10);
  env.Reset(&rng, obs.data());
  expert->Reset(env.task_env(), &rng);
  const double z0 = obs[kInsertObs + 2];
  StepResult r;
  do {
    expert->Act(env.task_env(), action.data());
    r = env.Step(action.data(), &rng, obs.data());
  } while (!r.done());
  ASSERT_TRUE(r.success);
  const double angle = JointQpos(*task, env.task_env().data(), "insert_turn");
  const double slide = JointQpos(*task, env.task_env().data(), "insert_slide");
  EXPECT_GE(angle, 1.5 * 2 * M_PI);
  EXPECT_LT(angle, 1.5 * 2 * M_PI + 0.5);  // the last step's overshoot
  // The coupling is a soft constraint: it lags about 0.6 mm while the leg
  // turns at 1.6 rad/s and under 0.1 mm at rest. A 4 mm pitch would be 1.5 mm
  // off here.
  EXPECT_NEAR(slide, -0.005 * angle / (2 * M_PI), 7e-4);
  EXPECT_NEAR(obs[kInsertObs + 2] - z0, slide, 1e-6);
}

// Seats the leg with the expert, lets go, then pushes the leg straight down
// with `push` newtons (an external force, so that the grasp cannot hold its
// yaw) for 50 steps; returns how far the thread turned meanwhile.
double TurnUnderPush(const std::string& text, double push) {
  auto task = MustMakeTask(Config(text));
  if (task == nullptr) return -1;
  Env env(task.get(), 0.0);
  std::unique_ptr<Expert> expert = task->NewExpert();
  Rng rng(7, 5);
  std::vector<float> obs(43), action(10);
  env.Reset(&rng, obs.data());
  expert->Reset(env.task_env(), &rng);
  for (int t = 0; t < 400 && env.task_env().StagesDone() < 2; ++t) {
    expert->Act(env.task_env(), action.data());
    env.Step(action.data(), &rng, obs.data());
  }
  EXPECT_EQ(env.task_env().StagesDone(), 2) << text;
  std::fill(action.begin(), action.end(), 0.0f);
  action[2] = 0.3f;   // the hand rises away from the leg
  action[9] = -1.0f;  // open
  for (int t = 0; t < 5; ++t) env.Step(action.data(), &rng, obs.data());
  const double start = JointQpos(*task, env.task_env().data(), "insert_turn");
  // The test owns the env; the task reads xfrc_applied as MuJoCo does.
  mjData* d = const_cast<mjData*>(env.task_env().data());
  const int leg = mj_name2id(task->model(), mjOBJ_BODY, "leg");
  d->xfrc_applied[6 * leg + 2] = -push;
  action[2] = 0.0f;
  for (int t = 0; t < 50; ++t) env.Step(action.data(), &rng, obs.data());
  return std::abs(JointQpos(*task, env.task_env().data(), "insert_turn") - start);
}

TEST(LegAssemblyTest, PushingASeatedLegDoesNotTurnTheThread) {
  // 40 N x 4 mm / 2 pi = 0.025 N m of back-drive against 0.15 N m of friction.
  // MuJoCo's friction is a soft constraint that creeps under any torque below
  // its limit; the insert's stiff friction settings keep that to ~0.001 rad
  // here (with the defaults it was 0.05).
  EXPECT_LT(TurnUnderPush("", 40.0), 0.005);
  // The check can fail: with little friction and a steep thread the same push
  // turns it (40 N x 8 mm / 2 pi = 0.051 N m against 0.005).
  EXPECT_GT(
      TurnUnderPush("leg_assembly { thread_friction_nm: 0.005 thread_pitch_mm: 8 turns: 1 }", 40.0),
      0.05);
}

}  // namespace
}  // namespace dehp::actor
