#include "actor/tasks/bimanual_insertion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "actor/env.h"
#include "actor/task.h"
#include "common/rng.h"
#include "common/text_config.h"
#include "tests/actor/task_test_util.h"

namespace dehp::actor {
namespace {

using testing::ExpertEpisode;
using testing::MustMakeTask;
using testing::RunExpert;

// Observation layout as documented in bimanual_insertion.h.
constexpr int kSyringeObs = 44;  // centre (3), quaternion (4)
constexpr int kNeedleObs = 51;   // centre (3), quaternion (4)
constexpr int kMouthObs = 58;
constexpr int kTipObs = 61;
constexpr double kLiftZ = 0.05;         // stage 1, m
constexpr double kAlignTol = 0.003;     // stage 2 default, m
constexpr double kInsertDepth = 0.010;  // stage 3 default, m
constexpr double kOpening = 0.003, kTipRadius = 0.002, kChamfer = 0.0015;

v1::TaskConfig Config(const std::string& text) {
  v1::TaskConfig config;
  EXPECT_TRUE(ParseTextConfig("name: 'bimanual_insertion' " + text, "test", &config).ok());
  return config;
}

// The needle tip relative to the bore, from the observation: axial > 0 in
// front of the mouth, < 0 inside; radial distance from the bore's axis.
struct TipInBore {
  double axial, radial;
};
TipInBore Tip(const std::vector<float>& obs) {
  const float* q = &obs[kSyringeObs + 3];
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  // First column of the rotation matrix: the syringe's axis in the world.
  const double u[3] = {1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)};
  double v[3], axial = 0;
  for (int i = 0; i < 3; ++i) {
    v[i] = obs[kTipObs + i] - obs[kMouthObs + i];
    axial += v[i] * u[i];
  }
  double r2 = 0;
  for (int i = 0; i < 3; ++i) r2 += (v[i] - axial * u[i]) * (v[i] - axial * u[i]);
  return {axial, std::sqrt(r2)};
}

TEST(BimanualInsertionTest, SpecDescribesTheTask) {
  auto task = MustMakeTask(Config(""));
  const TaskSpec& s = task->spec();
  EXPECT_EQ(s.name, "bimanual_insertion");
  EXPECT_EQ(s.obs_dim, 64);
  EXPECT_EQ(s.action_dim, 14);
  EXPECT_EQ(s.horizon, 16);
  EXPECT_EQ(s.max_steps, 300);
  EXPECT_EQ(s.num_stages, 3);
  EXPECT_NEAR(s.control_dt, 0.04, 1e-12);
  EXPECT_NEAR(s.substeps * task->model()->opt.timestep, s.control_dt, 1e-12);
  // Friction grasps only: no welds or other equality constraints.
  EXPECT_EQ(task->model()->neq, 0);
}

// Each stage switches on at its own event (the order and the latch are in
// task_contract_test.cc).
TEST(BimanualInsertionTest, EachStageSwitchesOnAtItsEvent) {
  auto task = MustMakeTask(Config(""));
  const ExpertEpisode e = RunExpert(*task, 0.0, Rng(7, 3));
  ASSERT_TRUE(e.success);
  EXPECT_EQ(e.stages.back(), 3);
  EXPECT_EQ(e.stages.front(), 0);
  int prev = 0;
  for (size_t t = 0; t < e.stages.size(); ++t) {
    const int s = e.stages[t];
    const TipInBore tip = Tip(e.obs[t]);
    if (s == 1 && prev == 0) {
      // Both objects up in the air, the needle still far from the bore.
      EXPECT_GT(e.obs[t][kSyringeObs + 2], kLiftZ);
      EXPECT_GT(e.obs[t][kNeedleObs + 2], kLiftZ);
      EXPECT_GT(tip.radial, 0.02);
    } else if (s == 2 && prev == 1) {
      EXPECT_LE(tip.radial, kAlignTol);
      EXPECT_GT(tip.axial, 0.0);  // aligned in front of the mouth
    } else if (s == 3 && prev == 2) {
      EXPECT_LE(tip.axial, -kInsertDepth);
    }
    prev = s;
  }
}

TEST(BimanualInsertionTest, NeedleStaysInsideTheBoreWalls) {
  // Past the chamfer the tip's axis can be at most the radial clearance (plus
  // contact softness) off the bore's axis.
  auto task = MustMakeTask(Config(""));
  for (int seed = 0; seed < 3; ++seed) {
    const ExpertEpisode e = RunExpert(*task, 0.0, Rng(7, seed));
    ASSERT_TRUE(e.success) << "seed " << seed;
    for (size_t t = 0; t < e.obs.size(); ++t) {
      const TipInBore tip = Tip(e.obs[t]);
      if (tip.axial < -(kChamfer + kTipRadius)) {
        EXPECT_LT(tip.radial, kOpening - kTipRadius + 0.0003) << "seed " << seed << " step " << t;
      }
    }
  }
}

TEST(BimanualInsertionTest, NeedleOneMillimetreTooWideNeverReachesDepth) {
  auto task =
      MustMakeTask(Config("bimanual_insertion { tip_radius_mm: 4 allow_interference: true }"));
  for (int seed = 0; seed < 4; ++seed) {
    const bool shove = seed >= 2;
    // Shoved: once aligned (stage 2), the needle arm's x action is -1 (full
    // speed toward the syringe), so the target runs 2 cm ahead of the hand:
    // about 40 N.
    auto push = [shove](const TaskEnv& env, float* act) {
      if (shove && env.StagesDone() >= 2) act[7] = -1.0f;
    };
    const ExpertEpisode e = RunExpert(*task, 0.0, Rng(7, seed), 300, push);
    EXPECT_FALSE(e.success);
    double deepest = 1.0;
    for (size_t t = 0; t < e.obs.size(); ++t) {
      ASSERT_LT(e.stages[t], 3) << "seed " << seed << " step " << t;
      const TipInBore tip = Tip(e.obs[t]);
      if (tip.radial < 0.003) deepest = std::min(deepest, tip.axial);
    }
    // The expert did push the tip into the mouth (a 4 mm ball on a 45°
    // chamfer around a 3 mm bore touches it 2.8 mm deep), but it stopped
    // there, far from the 10 mm stage depth, even when shoved.
    EXPECT_LT(deepest, -0.001) << "seed " << seed;
    EXPECT_GT(deepest, -0.0035) << "seed " << seed << (shove ? " (shoved)" : "");
  }
}

TEST(BimanualInsertionTest, ObjectsAreJitteredWithinTheSquare) {
  auto task = MustMakeTask(Config(""));
  auto env = task->NewEnv();
  std::vector<float> obs(task->spec().obs_dim);
  // Syringe xy, needle xy: min and max over resets.
  std::array<double, 4> lo, hi;
  lo.fill(1e9);
  hi.fill(-1e9);
  for (int seed = 0; seed < 60; ++seed) {
    Rng rng(5, seed);
    env->Reset(&rng);
    env->Observe(obs.data());
    const double v[4] = {obs[kSyringeObs], obs[kSyringeObs + 1], obs[kNeedleObs],
                         obs[kNeedleObs + 1]};
    for (int i = 0; i < 4; ++i) {
      lo[i] = std::min(lo[i], v[i]);
      hi[i] = std::max(hi[i], v[i]);
    }
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_LE(hi[i] - lo[i], 0.050) << i;
    EXPECT_GT(hi[i] - lo[i], 0.035) << i;
  }
}

TEST(BimanualInsertionTest, ZeroActionHoldsBothHandsStill) {
  auto task = MustMakeTask(Config(""));
  Env env(task.get(), 0.0);
  std::vector<float> obs(task->spec().obs_dim), act(task->spec().action_dim, 0.0f);
  act[6] = act[13] = -1.0f;  // grippers open, as at reset
  Rng rng(1, 0);
  env.Reset(&rng, obs.data());
  const std::vector<float> start = obs;
  for (int t = 0; t < 50; ++t) ASSERT_FALSE(env.Step(act.data(), &rng, obs.data()).done());
  for (int arm = 0; arm < 2; ++arm) {
    const int o = 22 * arm;
    const double drift =
        std::hypot(obs[o] - start[o], obs[o + 1] - start[o + 1], obs[o + 2] - start[o + 2]);
    EXPECT_LT(drift, 0.001) << "arm " << arm;
  }
}

// The syringe's bore axis when the needle is aligned (stage 2 switches on):
// its yaw about z and its pitch (mouth up), degrees, from the observation.
struct MeetingAxis {
  double yaw_deg, pitch_deg;
};
std::vector<MeetingAxis> AxesAtAlignment(const Task& task, int seeds) {
  std::vector<MeetingAxis> out;
  for (int seed = 0; seed < seeds; ++seed) {
    const ExpertEpisode e = RunExpert(task, 0.0, Rng(7, seed));
    EXPECT_TRUE(e.success) << "seed " << seed;
    for (size_t t = 0; t < e.stages.size(); ++t) {
      if (e.stages[t] < 2) continue;
      const float* q = &e.obs[t][kSyringeObs + 3];
      const double w = q[0], x = q[1], y = q[2], z = q[3];
      const double u[3] = {1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)};
      out.push_back({std::atan2(u[1], u[0]) * 180 / M_PI, std::asin(u[2]) * 180 / M_PI});
      break;
    }
  }
  return out;
}

TEST(BimanualInsertionTest, MeetingPoseIsAlongXOrDrawnWithinTheConfiguredRanges) {
  // Default: the straight meeting of the published traces.
  for (const MeetingAxis& a : AxesAtAlignment(*MustMakeTask(Config("")), 5)) {
    EXPECT_LT(std::abs(a.yaw_deg), 3.0);
    EXPECT_LT(std::abs(a.pitch_deg), 3.0);
  }
  // Tilted: every episode meets at its own axis, within the ranges (plus the
  // expert's 0.03 rad tolerance and the sag of the held objects).
  const std::vector<MeetingAxis> tilted = AxesAtAlignment(
      *MustMakeTask(Config("bimanual_insertion { meet_yaw_deg: 30 meet_pitch_deg: 20 }")), 10);
  ASSERT_EQ(tilted.size(), 10u);
  double max_yaw = 0, max_pitch = 0;
  for (const MeetingAxis& a : tilted) {
    EXPECT_LT(std::abs(a.yaw_deg), 33.0);
    EXPECT_LT(std::abs(a.pitch_deg), 23.0);
    max_yaw = std::max(max_yaw, std::abs(a.yaw_deg));
    max_pitch = std::max(max_pitch, std::abs(a.pitch_deg));
  }
  EXPECT_GT(max_yaw, 10.0);
  EXPECT_GT(max_pitch, 5.0);
}

TEST(BimanualInsertionTest, OutOfRangeConfigIsInvalidArgument) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"bimanual_insertion { opening_radius_mm: 0.5 }", "opening_radius_mm"},
      {"bimanual_insertion { opening_radius_mm: 7 }", "opening_radius_mm"},
      {"bimanual_insertion { tip_radius_mm: 3 }", "tip_radius_mm"},
      {"bimanual_insertion { tip_radius_mm: 0.1 }", "tip_radius_mm"},
      {"bimanual_insertion { tip_radius_mm: 9 allow_interference: true }", "tip_radius_mm"},
      {"bimanual_insertion { chamfer_mm: -1 }", "chamfer_mm"},
      {"bimanual_insertion { randomization_mm: 50 }", "randomization_mm"},
      {"bimanual_insertion { object_yaw_deg: 40 }", "object_yaw_deg"},
      {"bimanual_insertion { max_step_mm: 0 }", "max_step_mm"},
      {"bimanual_insertion { max_rotation_deg: 30 }", "max_rotation_deg"},
      {"bimanual_insertion { insert_depth_mm: 40 }", "insert_depth_mm"},
      {"bimanual_insertion { align_tolerance_mm: 0 }", "align_tolerance_mm"},
      {"bimanual_insertion { meet_yaw_deg: 50 }", "meet_yaw_deg"},
      {"bimanual_insertion { meet_yaw_deg: -1 }", "meet_yaw_deg"},
      {"bimanual_insertion { meet_pitch_deg: 31 }", "meet_pitch_deg"},
  };
  for (const auto& [text, field] : bad) {
    auto task = MakeTask(Config(text));
    ASSERT_FALSE(task.ok()) << text;
    EXPECT_EQ(task.status().code(), absl::StatusCode::kInvalidArgument) << text;
    EXPECT_NE(std::string(task.status().message()).find(field), std::string::npos) << task.status();
  }
  // A needle wider than the bore is accepted only as a physics test.
  EXPECT_TRUE(
      MakeTask(Config("bimanual_insertion { tip_radius_mm: 4 allow_interference: true }")).ok());
}

}  // namespace
}  // namespace dehp::actor
