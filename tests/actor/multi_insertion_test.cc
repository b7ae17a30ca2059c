#include "actor/tasks/multi_insertion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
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

// Geometry and observation layout as documented in multi_insertion.h.
constexpr double kFixtureTop = 0.025;     // hole depth, m
constexpr double kInsertDepth = 0.015;    // stage depth below the top, m
constexpr double kPegHalfHeight = 0.035;  // 70 mm pegs
constexpr int kPegObs = 22;               // peg k: pos at 22 + 7k, quat at 25 + 7k
constexpr int kHoleObs = 43;              // hole k: xy at 43 + 2k

v1::TaskConfig Config(const std::string& text) {
  v1::TaskConfig config;
  EXPECT_TRUE(ParseTextConfig("name: 'multi_insertion' " + text, "test", &config).ok());
  return config;
}

// World position of peg k's bottom centre, from the observation.
std::array<double, 3> PegBottom(const std::vector<float>& obs, int k) {
  const float* p = &obs[kPegObs + 7 * k];
  const double w = p[3], x = p[4], y = p[5], z = p[6];
  // Third column of the rotation matrix: the peg's axis in the world.
  const double ax = 2 * (x * z + w * y), ay = 2 * (y * z - w * x), az = 1 - 2 * (x * x + y * y);
  return {p[0] - kPegHalfHeight * ax, p[1] - kPegHalfHeight * ay, p[2] - kPegHalfHeight * az};
}

TEST(MultiInsertionTest, SpecDescribesTheTask) {
  auto task = MustMakeTask(Config(""));
  const TaskSpec& s = task->spec();
  EXPECT_EQ(s.name, "multi_insertion");
  EXPECT_EQ(s.obs_dim, 49);
  EXPECT_EQ(s.action_dim, 7);
  EXPECT_EQ(s.horizon, 16);
  EXPECT_EQ(s.max_steps, 640);
  EXPECT_EQ(s.num_stages, 3);
  EXPECT_NEAR(s.control_dt, 0.04, 1e-12);
  EXPECT_NEAR(s.substeps * task->model()->opt.timestep, s.control_dt, 1e-12);
}

TEST(MultiInsertionTest, RelativeFeaturesAreClippedDifferencesOfTheAbsoluteOnes) {
  auto plain = MustMakeTask(Config(""));
  auto rel = MustMakeTask(Config("multi_insertion { relative_features: true }"));
  ASSERT_EQ(rel->spec().obs_dim, 64);
  const ExpertEpisode a = RunExpert(*plain, 0.05, Rng(7, 3), 400);
  const ExpertEpisode b = RunExpert(*rel, 0.05, Rng(7, 3), 400);
  ASSERT_EQ(a.obs.size(), b.obs.size());
  int clipped = 0, unclipped = 0;
  for (size_t t = 0; t < b.obs.size(); t += 7) {
    const std::vector<float>& o = b.obs[t];
    // The first 49 entries are the plain observation, step for step.
    for (int i = 0; i < 49; ++i) ASSERT_EQ(o[i], a.obs[t][i]) << "t " << t << " i " << i;
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < 3; ++i) {
        const double d = o[kPegObs + 7 * k + i] - o[i];
        EXPECT_NEAR(o[49 + 3 * k + i], std::clamp(d, -0.05, 0.05), 1e-6) << "peg " << k;
        (std::abs(d) > 0.05 ? clipped : unclipped)++;
      }
      const std::array<double, 3> bottom = PegBottom(o, k);
      for (int i = 0; i < 2; ++i) {
        const double d = o[kHoleObs + 2 * k + i] - bottom[i];
        EXPECT_NEAR(o[58 + 2 * k + i], std::clamp(d, -0.02, 0.02), 1e-5) << "hole " << k;
      }
    }
  }
  // The episode exercises both sides of the clip.
  EXPECT_GT(clipped, 0);
  EXPECT_GT(unclipped, 0);
}

// The task's own physics and the 4 ms timestep of the Table 1 task
// (configs/multi_insertion_rack_dt4.textproto).
const char* const kPhysics[] = {"", "physics { timestep_ms: 4 }"};

TEST(MultiInsertionTest, PhysicsConfigSetsTimestepAndSubsteps) {
  auto base = MustMakeTask(Config(""));
  EXPECT_EQ(base->spec().substeps, 20);
  auto fast =
      MustMakeTask(Config("physics { timestep_ms: 4 iterations: 30 tolerance: 1e-7 "
                          "solver: 'cg' cone: 'elliptic' }"));
  EXPECT_EQ(fast->spec().substeps, 10);
  EXPECT_DOUBLE_EQ(fast->spec().control_dt, base->spec().control_dt);
  // The same actions move the hand about as far in the same 40 ms.
  Env a(base.get(), 0.0), b(fast.get(), 0.0);
  std::vector<float> oa(base->spec().obs_dim), ob(fast->spec().obs_dim), act(7, 0.0f);
  Rng ra(3, 1), rb(3, 1);
  a.Reset(&ra, oa.data());
  b.Reset(&rb, ob.data());
  act[0] = 1.0f;
  const float x0 = oa[0];
  for (int t = 0; t < 10; ++t) {
    a.Step(act.data(), &ra, oa.data());
    b.Step(act.data(), &rb, ob.data());
  }
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(oa[i], ob[i], 0.002) << "hand axis " << i;
  EXPECT_GT(oa[0] - x0, 0.04);  // 10 steps of up to 10 mm
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"physics { timestep_ms: 3 }", "does not divide"},
      {"physics { timestep_ms: 0 }", "timestep_ms"},
      {"physics { timestep_ms: 50 }", "timestep_ms"},
      {"physics { iterations: 0 }", "iterations"},
      {"physics { tolerance: -1 }", "tolerance"},
      {"physics { solver: 'fast' }", "solver"},
      {"physics { cone: 'round' }", "cone"},
  };
  for (const auto& [text, field] : bad) {
    auto task = MakeTask(Config(text));
    ASSERT_FALSE(task.ok()) << text;
    EXPECT_EQ(task.status().code(), absl::StatusCode::kInvalidArgument) << text;
    EXPECT_NE(std::string(task.status().message()).find(field), std::string::npos) << task.status();
  }
  v1::TaskConfig point;
  point.set_name("point_insert");
  point.mutable_physics()->set_timestep_ms(4);
  EXPECT_FALSE(MakeTask(point).ok());
}

// Stage s switches on when peg s sits in hole s (the order and the latch are
// in task_contract_test.cc).
TEST(MultiInsertionTest, EachStageIsItsPegSeatedInItsHole) {
  auto task = MustMakeTask(Config(""));
  const ExpertEpisode e = RunExpert(*task, 0.0, Rng(7, 3));
  ASSERT_TRUE(e.success);
  EXPECT_EQ(e.stages.back(), 3);
  int prev = 0;
  for (size_t t = 0; t < e.stages.size(); ++t) {
    const int s = e.stages[t];
    if (s > prev) {
      // Stage s is peg s-1 sitting in hole s-1 to depth; later pegs are still
      // far from their holes.
      const int k = s - 1;
      const auto b = PegBottom(e.obs[t], k);
      const float* hole = &e.obs[t][kHoleObs + 2 * k];
      EXPECT_LT(b[2], kFixtureTop - kInsertDepth);
      EXPECT_LT(std::hypot(b[0] - hole[0], b[1] - hole[1]), 0.005);
      for (int later = s; later < 3; ++later) {
        const auto bl = PegBottom(e.obs[t], later);
        const float* hl = &e.obs[t][kHoleObs + 2 * later];
        EXPECT_GT(std::hypot(bl[0] - hl[0], bl[1] - hl[1]), 0.05) << "peg " << later;
      }
    }
    prev = s;
  }
}

TEST(MultiInsertionTest, PegOneMillimetreTooWideNeverReachesDepth) {
  for (const char* physics : kPhysics) {
    SCOPED_TRACE(physics);
    auto task = MustMakeTask(Config(absl::StrCat(
        "multi_insertion { peg1_clearance_mm: -1 allow_interference: true } ", physics)));
    for (int seed = 0; seed < 3; ++seed) {
      const ExpertEpisode e = RunExpert(*task, 0.0, Rng(7, seed), 300);
      EXPECT_FALSE(e.success);
      double lowest_near_hole = 1.0;
      for (size_t t = 0; t < e.obs.size(); ++t) {
        ASSERT_EQ(e.stages[t], 0) << "seed " << seed << " step " << t;
        const auto b = PegBottom(e.obs[t], 0);
        const float* hole = &e.obs[t][kHoleObs];
        if (std::hypot(b[0] - hole[0], b[1] - hole[1]) < 0.01) {
          lowest_near_hole = std::min(lowest_near_hole, b[2]);
        }
      }
      // The expert did press the peg onto the mouth (down into the 1.5 mm
      // chamfer), but it stayed there: more than 20 mm above the hole bottom.
      EXPECT_LT(lowest_near_hole, kFixtureTop + 0.001) << "seed " << seed;
      EXPECT_GT(lowest_near_hole, kFixtureTop - 0.005) << "seed " << seed;
    }
  }
}

TEST(MultiInsertionTest, ObjectsAreJitteredWithinTheSquare) {
  auto task = MustMakeTask(Config(""));
  auto env = task->NewEnv();
  std::vector<float> obs(task->spec().obs_dim);
  // Peg xy (3 x 2) then hole xy (3 x 2): min and max over resets.
  std::vector<double> lo(12, 1e9), hi(12, -1e9);
  for (int seed = 0; seed < 60; ++seed) {
    Rng rng(5, seed);
    env->Reset(&rng);
    env->Observe(obs.data());
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < 2; ++i) {
        const double peg = obs[kPegObs + 7 * k + i], hole = obs[kHoleObs + 2 * k + i];
        lo[2 * k + i] = std::min(lo[2 * k + i], peg);
        hi[2 * k + i] = std::max(hi[2 * k + i], peg);
        lo[6 + 2 * k + i] = std::min(lo[6 + 2 * k + i], hole);
        hi[6 + 2 * k + i] = std::max(hi[6 + 2 * k + i], hole);
      }
    }
  }
  for (int i = 0; i < 12; ++i) {
    EXPECT_LE(hi[i] - lo[i], 0.070) << i;
    EXPECT_GT(hi[i] - lo[i], 0.050) << i;
  }
}

TEST(MultiInsertionTest, SharedJitterMovesAllPegsTogetherAndAllHolesTogether) {
  auto task = MustMakeTask(Config("multi_insertion { shared_jitter: true randomization_mm: 20 }"));
  auto env = task->NewEnv();
  std::vector<float> obs(task->spec().obs_dim);
  double peg_spread = 0, hole_spread = 0, rack_minus_plate = 0;
  std::vector<double> first;
  for (int seed = 0; seed < 30; ++seed) {
    Rng rng(5, seed);
    env->Reset(&rng);
    env->Observe(obs.data());
    // The layout relative to peg 1 and hole 1 is the nominal one in every
    // episode: peg k - peg 1 and hole k - hole 1 never change.
    std::vector<double> rel;
    for (int k = 1; k < 3; ++k) {
      for (int i = 0; i < 2; ++i) {
        rel.push_back(obs[kPegObs + 7 * k + i] - obs[kPegObs + i]);
        rel.push_back(obs[kHoleObs + 2 * k + i] - obs[kHoleObs + i]);
      }
    }
    if (first.empty()) first = rel;
    for (size_t j = 0; j < rel.size(); ++j) EXPECT_NEAR(rel[j], first[j], 1e-6) << seed;
    // Offsets of the rack and of the plate from their nominal places (peg 1
    // at (0.40, 0.15), hole 1 at (0.58, -0.15)).
    const double rack = obs[kPegObs] - 0.40, plate = obs[kHoleObs] - 0.58;
    EXPECT_LE(std::abs(rack), 0.020 + 1e-6);
    EXPECT_LE(std::abs(plate), 0.020 + 1e-6);
    peg_spread = std::max(peg_spread, std::abs(rack));
    hole_spread = std::max(hole_spread, std::abs(plate));
    rack_minus_plate = std::max(rack_minus_plate, std::abs(rack - plate));
  }
  // ... while the rack and the plate themselves do move, independently.
  EXPECT_GT(peg_spread, 0.012);
  EXPECT_GT(hole_spread, 0.012);
  EXPECT_GT(rack_minus_plate, 0.010);
}

TEST(MultiInsertionTest, ZeroActionHoldsTheHandStill) {
  auto task = MustMakeTask(Config(""));
  Env env(task.get(), 0.0);
  std::vector<float> obs(task->spec().obs_dim), act(task->spec().action_dim, 0.0f);
  act[6] = -1.0f;  // gripper open, as at reset
  Rng rng(1, 0);
  env.Reset(&rng, obs.data());
  const std::vector<float> start = obs;
  for (int t = 0; t < 50; ++t) ASSERT_FALSE(env.Step(act.data(), &rng, obs.data()).done());
  const double drift = std::hypot(obs[0] - start[0], obs[1] - start[1], obs[2] - start[2]);
  EXPECT_LT(drift, 0.001);
}

TEST(MultiInsertionTest, ActionsMoveTheHandByTheirPhysicalScale) {
  // 10 mm and 6° per control step for a full action (the config defaults).
  auto task = MustMakeTask(Config(""));
  Env env(task.get(), 0.0);
  std::vector<float> obs(task->spec().obs_dim), act(task->spec().action_dim, 0.0f);
  Rng rng(1, 0);
  env.Reset(&rng, obs.data());
  const std::vector<float> start = obs;
  // Half actions, slow enough that the target never runs into its lead limit.
  act[6] = -1.0f;
  act[0] = 0.5f;  // +x
  act[5] = 0.5f;  // yaw about world z
  for (int t = 0; t < 10; ++t) env.Step(act.data(), &rng, obs.data());
  act[0] = act[5] = 0.0f;
  for (int t = 0; t < 15; ++t) env.Step(act.data(), &rng, obs.data());
  EXPECT_NEAR(obs[0] - start[0], 0.05, 0.003);
  EXPECT_NEAR(obs[1] - start[1], 0.0, 0.003);
  EXPECT_NEAR(obs[2] - start[2], 0.0, 0.003);
  // Yaw of the first rotation column, projected on the table.
  const double yaw0 = std::atan2(start[4], start[3]), yaw1 = std::atan2(obs[4], obs[3]);
  EXPECT_NEAR(std::remainder(yaw1 - yaw0, 2 * M_PI), 10 * 3.0 * M_PI / 180, 0.02);
}

TEST(MultiInsertionTest, OutOfRangeConfigIsInvalidArgument) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"multi_insertion { peg1_clearance_mm: 0 }", "peg1_clearance_mm"},
      {"multi_insertion { peg3_clearance_mm: -1 }", "peg3_clearance_mm"},
      {"multi_insertion { peg2_clearance_mm: 13 }", "peg2_clearance_mm"},
      {"multi_insertion { clearance_scale: 0 }", "clearance_scale"},
      {"multi_insertion { randomization_mm: 50 }", "randomization_mm"},
      {"multi_insertion { peg_yaw_deg: -1 }", "peg_yaw_deg"},
      {"multi_insertion { max_step_mm: 0 }", "max_step_mm"},
      {"multi_insertion { max_rotation_deg: 30 }", "max_rotation_deg"},
      {"multi_insertion { chamfer_mm: 6 }", "chamfer_mm"},
  };
  for (const auto& [text, field] : bad) {
    auto task = MakeTask(Config(text));
    ASSERT_FALSE(task.ok()) << text;
    EXPECT_EQ(task.status().code(), absl::StatusCode::kInvalidArgument) << text;
    EXPECT_NE(std::string(task.status().message()).find(field), std::string::npos) << task.status();
  }
  // A peg wider than its hole is accepted only as a physics test.
  EXPECT_TRUE(
      MakeTask(Config("multi_insertion { peg1_clearance_mm: -1 allow_interference: true }")).ok());
}

}  // namespace
}  // namespace dehp::actor
