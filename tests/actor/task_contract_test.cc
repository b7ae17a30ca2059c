// What every task promises (actor/task.h, actor/env.h), checked on each task
// and physics variant the project ships: a coherent spec, deterministic
// resets, an expert that succeeds with and without action noise, stages that
// switch on in order and stay latched, bit-identical replays, the episode
// limit, and a non-finite action ending the episode as a warning. What only
// one task has (its geometry, its config checks) stays in its own test file.
#include <cmath>
#include <cstring>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/task.h"
#include "common/dehp/obs_bounds.h"
#include "common/rng.h"
#include "gtest/gtest.h"
#include "tests/actor/task_test_util.h"

namespace dehp::actor {
namespace {

using testing::ExpertEpisode;
using testing::MustMakeTask;
using testing::RunExpert;

struct TaskCase {
  const char* label;   // gtest name
  const char* config;  // TaskConfig text
  int clean_min;       // expert successes of 20 without noise, at least
  double noise;        // action noise of the noisy expert
  int noisy_min;       // expert successes of 10 with it, at least
  int replay_steps;    // steps compared by the replay test
};

// gtest prints a failing case by its label.
void PrintTo(const TaskCase& c, std::ostream* os) { *os << c.label; }

const TaskCase kCases[] = {
    {"point_insert", "name: 'point_insert'", 20, 0.1, 8, 100},
    {"point_insert_obstacle", "name: 'point_insert' point_insert { obstacle: true }", 19, 0.1, 8,
     100},
    // H = 16, a hole that jumps 5 mm once the peg is near, and the expert's
    // memoryless precision law (the quickstart candidates of issue 13 item 6).
    {"point_insert_h16_jump_feedback",
     "name: 'point_insert' point_insert { obstacle: true horizon: 16 hole_jump_mm: 5 "
     "feedback_descent: true }",
     20, 0.1, 9, 100},
    {"multi_insertion", "name: 'multi_insertion'", 19, 0.1, 8, 150},
    // The Table 1 task's 4 ms timestep (configs/multi_insertion_rack_dt4.textproto).
    {"multi_insertion_dt4", "name: 'multi_insertion' physics { timestep_ms: 4 }", 19, 0.1, 8, 150},
    {"bimanual_insertion", "name: 'bimanual_insertion'", 18, 0.1, 7, 120},
    // A mid-air meeting at a drawn yaw and pitch (issue 15), at 4 ms as shipped
    // (configs/bimanual_insertion_tilted.textproto; its 200-step limit is left
    // out because the limit test sets its own).
    {"bimanual_insertion_tilted_dt4",
     "name: 'bimanual_insertion' physics { timestep_ms: 4 } "
     "bimanual_insertion { meet_yaw_deg: 30 meet_pitch_deg: 20 }",
     18, 0.1, 7, 120},
    // Pick, insert into a keyed thread, screw two turns (issue 15): the task's
    // defaults, and the medium randomisation at 4 ms as shipped
    // (configs/leg_assembly_med.textproto).
    {"leg_assembly", "name: 'leg_assembly'", 19, 0.1, 9, 200},
    {"leg_assembly_med_dt4",
     "name: 'leg_assembly' physics { timestep_ms: 4 } "
     "leg_assembly { randomization_mm: 25 leg_yaw_deg: 30 table_yaw_deg: 15 }",
     19, 0.1, 9, 200},
};

class TaskContractTest : public ::testing::TestWithParam<TaskCase> {
 protected:
  void SetUp() override {
    task_ = MustMakeTask(GetParam().config);
    ASSERT_NE(task_, nullptr);
  }
  std::unique_ptr<Task> task_;
};

TEST_P(TaskContractTest, SpecIsCoherent) {
  const TaskSpec& s = task_->spec();
  EXPECT_GT(s.obs_dim, 0);
  EXPECT_GT(s.action_dim, 0);
  EXPECT_GE(s.horizon, 1);
  EXPECT_LE(s.horizon, s.max_steps);
  EXPECT_GE(s.num_stages, 1);
  EXPECT_LE(s.reward_min, 0.0);
  EXPECT_GE(s.reward_max, 1.0);
  EXPECT_GE(s.substeps, 1);
  EXPECT_NEAR(s.substeps * task_->model()->opt.timestep, s.control_dt, 1e-12);
  // The named observation keys (robomimic layout) tile the observation.
  int keyed = 0;
  for (const auto& [name, size] : s.obs_keys) {
    EXPECT_FALSE(name.empty());
    EXPECT_GT(size, 0) << name;
    keyed += size;
  }
  EXPECT_EQ(keyed, s.obs_dim);
}

TEST_P(TaskContractTest, ResetIsDeterministicFiniteAndRandomised) {
  const int n = task_->spec().obs_dim;
  Env env(task_.get(), 0.0);
  std::vector<float> a(n), b(n), c(n);
  Rng ra(3, 1), rb(3, 1), rc(3, 2);
  env.Reset(&ra, a.data());
  env.Reset(&rb, b.data());
  env.Reset(&rc, c.data());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), n * sizeof(float)), 0);
  EXPECT_NE(a, c) << "two seeds gave the same initial state";
  for (int i = 0; i < n; ++i) EXPECT_TRUE(std::isfinite(a[i])) << "obs " << i;
  EXPECT_EQ(env.t(), 0);
}

// Rewards are 1 on the success step and 0 everywhere else; a success is all
// stages done and terminates.
void ExpectRewardsMatchTheOutcome(const ExpertEpisode& e, int num_stages) {
  for (size_t t = 0; t + 1 < e.rewards.size(); ++t) ASSERT_EQ(e.rewards[t], 0.0f) << "step " << t;
  EXPECT_EQ(e.rewards.back(), e.success ? 1.0f : 0.0f);
  if (e.success) {
    EXPECT_TRUE(e.terminated);
    EXPECT_EQ(e.stages.back(), num_stages);
  } else {
    EXPECT_LT(e.stages.back(), num_stages);
  }
}

TEST_P(TaskContractTest, ExpertSucceedsWithoutNoise) {
  int ok = 0;
  for (int seed = 0; seed < 20; ++seed) {
    const ExpertEpisode e = RunExpert(*task_, 0.0, Rng(7, seed));
    EXPECT_FALSE(e.warning) << "seed " << seed;
    ExpectRewardsMatchTheOutcome(e, task_->spec().num_stages);
    ok += e.success;
  }
  EXPECT_GE(ok, GetParam().clean_min);
}

TEST_P(TaskContractTest, ExpertToleratesActionNoise) {
  int ok = 0;
  for (int seed = 100; seed < 110; ++seed) {
    const ExpertEpisode e = RunExpert(*task_, GetParam().noise, Rng(7, seed));
    EXPECT_FALSE(e.warning) << "seed " << seed;
    ExpectRewardsMatchTheOutcome(e, task_->spec().num_stages);
    ok += e.success;
  }
  EXPECT_GE(ok, GetParam().noisy_min);
}

TEST_P(TaskContractTest, StagesSwitchOnInOrderAndStayLatched) {
  const int num_stages = task_->spec().num_stages;
  for (int seed = 0; seed < 3; ++seed) {
    const ExpertEpisode e = RunExpert(*task_, 0.0, Rng(7, seed));
    ASSERT_TRUE(e.success) << "seed " << seed;
    int prev = 0, switches = 0;
    for (size_t t = 0; t < e.stages.size(); ++t) {
      const int s = e.stages[t];
      ASSERT_GE(s, prev) << "stages went back at step " << t;
      ASSERT_LE(s, prev + 1) << "two stages at once at step " << t;
      switches += s > prev;
      prev = s;
    }
    EXPECT_EQ(switches, num_stages);
  }
}

TEST_P(TaskContractTest, SameSeedGivesBitIdenticalTrajectory) {
  const TaskCase& c = GetParam();
  const ExpertEpisode a = RunExpert(*task_, c.noise, Rng(7, 11), c.replay_steps);
  const ExpertEpisode b = RunExpert(*task_, c.noise, Rng(7, 11), c.replay_steps);
  const ExpertEpisode other = RunExpert(*task_, c.noise, Rng(7, 12), c.replay_steps);
  ASSERT_EQ(a.obs.size(), b.obs.size());
  ASSERT_GT(a.obs.size(), 10u);
  for (size_t t = 0; t < a.obs.size(); ++t) {
    ASSERT_EQ(std::memcmp(a.obs[t].data(), b.obs[t].data(), a.obs[t].size() * sizeof(float)), 0)
        << "step " << t;
  }
  EXPECT_EQ(a.stages, b.stages);
  EXPECT_NE(a.obs.back(), other.obs.back());
}

TEST_P(TaskContractTest, EpisodeIsCutAtMaxSteps) {
  auto task = MustMakeTask(std::string(GetParam().config) + " max_steps: 9");
  ASSERT_NE(task, nullptr);
  ASSERT_EQ(task->spec().max_steps, 9);
  const ExpertEpisode e = RunExpert(*task, 0.0, Rng(7, 0));
  EXPECT_EQ(e.steps, 9);
  EXPECT_TRUE(e.truncated);
  EXPECT_FALSE(e.terminated);
  EXPECT_FALSE(e.warning);
  EXPECT_EQ(e.rewards.back(), 0.0f);
}

TEST_P(TaskContractTest, NonFiniteActionTruncatesTheEpisodeAsAWarning) {
  Env env(task_.get(), 0.0);
  std::vector<float> obs(task_->spec().obs_dim);
  std::vector<float> bad(task_->spec().action_dim, std::numeric_limits<float>::quiet_NaN());
  Rng rng(1, 0);
  env.Reset(&rng, obs.data());
  // One good step first, so that the obs before the warning is not the reset's.
  std::vector<float> zero(task_->spec().action_dim, 0.0f);
  env.Step(zero.data(), &rng, obs.data());
  const std::vector<float> before = obs;
  std::vector<float> out(obs.size(), -12345.0f);  // a caller's buffer need not hold the obs
  const StepResult r = env.Step(bad.data(), &rng, out.data());
  EXPECT_TRUE(r.truncated);
  EXPECT_TRUE(r.warning);
  // The blown-up (or MuJoCo-reset) state is not reported: the last real obs is.
  EXPECT_EQ(out, before);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.reward, 0.0f);
  EXPECT_EQ(env.warning_episodes(), 1);
}

TEST_P(TaskContractTest, AnObservationPastItsBoundsEndsTheEpisodeAsAWarning) {
  Env env(task_.get(), 0.0);
  const int n = task_->spec().obs_dim;
  std::vector<float> obs(n);
  Rng rng(1, 0);
  env.Reset(&rng, obs.data());
  std::vector<float> zero(task_->spec().action_dim, 0.0f);
  env.Step(zero.data(), &rng, obs.data());
  // Bounds that the current obs is just inside and a moving arm leaves at once.
  const std::vector<float> before = obs;
  env.SetObservationBounds(before, before);
  std::vector<float> push(task_->spec().action_dim, 1.0f);
  std::vector<float> out(n, -12345.0f);
  const StepResult r = env.Step(push.data(), &rng, out.data());
  EXPECT_TRUE(r.truncated);
  EXPECT_TRUE(r.warning);
  EXPECT_EQ(out, before);  // the last observation inside them
  EXPECT_EQ(env.warning_episodes(), 1);
  // Wide bounds change nothing.
  Env free_env(task_.get(), 0.0);
  free_env.Reset(&rng, obs.data());
  free_env.SetObservationBounds(std::vector<float>(n, -1e6f), std::vector<float>(n, 1e6f));
  EXPECT_FALSE(free_env.Step(push.data(), &rng, obs.data()).warning);
}

TEST(SaneObsBoundsTest, WidensTheDemoRangeByTheMarginAndTheSlack) {
  const ObsBounds b = SaneObsBounds({0.0f, -1.0f}, {1.0f, 1.0f}, 10.0);
  ASSERT_EQ(b.lo.size(), 2u);
  EXPECT_FLOAT_EQ(b.lo[0], -10.0f - kSaneObsSlack);
  EXPECT_FLOAT_EQ(b.hi[0], 11.0f + kSaneObsSlack);
  EXPECT_FLOAT_EQ(b.lo[1], -21.0f - kSaneObsSlack);
  EXPECT_FLOAT_EQ(b.hi[1], 21.0f + kSaneObsSlack);
}

INSTANTIATE_TEST_SUITE_P(AllTasks, TaskContractTest, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<TaskCase>& info) {
                           return std::string(info.param.label);
                         });

}  // namespace
}  // namespace dehp::actor
