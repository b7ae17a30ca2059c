#include "actor/tasks/point_insert.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "actor/batched_envs.h"
#include "actor/env.h"
#include "actor/task.h"
#include "common/thread_pool.h"
#include "gtest/gtest.h"
#include "tests/actor/task_test_util.h"

namespace dehp::actor {
namespace {

// The expert's episode (tests/actor/task_test_util.h), with what these tests
// read from it: the lowest peg height and the step the stage switched on.
struct EpisodeLog {
  bool success = false;
  int length = 0;
  double min_z = 1e9;
  int first_stage_step = -1;
};

EpisodeLog RunExpert(const Task& task, double noise, uint64_t seed) {
  const testing::ExpertEpisode e = testing::RunExpert(task, noise, Rng(seed, 0));
  EpisodeLog log;
  log.success = e.success;
  log.length = e.steps;
  for (size_t t = 0; t < e.obs.size(); ++t) {
    log.min_z = std::min<double>(log.min_z, e.obs[t][2]);
    if (e.stages[t] > 0 && log.first_stage_step < 0) log.first_stage_step = static_cast<int>(t) + 1;
  }
  return log;
}

TEST(PointInsertTest, OversizedPegNeverReachesDepthNorPassesThePlate) {
  v1::TaskConfig config;
  config.mutable_point_insert()->set_clearance_mm(-1.0);  // peg 1 mm wider than the hole
  config.mutable_point_insert()->set_allow_interference(true);
  auto task = testing::MustMakeTask(config);
  for (int s = 0; s < 10; ++s) {
    const EpisodeLog log = RunExpert(*task, 0.0, 500 + s);
    EXPECT_FALSE(log.success);
    EXPECT_EQ(log.length, task->spec().max_steps);
    // Pushed onto the rim, the peg may sink into the soft contact by about a
    // millimetre, never through the 20 mm plate.
    EXPECT_GT(log.min_z, -0.003) << "seed " << s;
  }
}

TEST(PointInsertTest, StageFlagSwitchesAtInsertionAndEndsTheEpisode) {
  v1::TaskConfig config;
  auto task = testing::MustMakeTask(config);
  const EpisodeLog log = RunExpert(*task, 0.0, 7);
  ASSERT_TRUE(log.success);
  // The stage completes on the very step that ends the episode with reward 1.
  EXPECT_EQ(log.first_stage_step, log.length);
  EXPECT_LT(log.min_z, -0.015);
}

TEST(PointInsertTest, BadConfigsGiveClearErrors) {
  v1::TaskConfig config;
  config.mutable_point_insert()->set_clearance_mm(-1.0);
  auto t = MakeTask(config);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(t.status().message().find("clearance_mm"), std::string::npos) << t.status();

  v1::TaskConfig unknown;
  unknown.set_name("peg_in_hole_9000");
  t = MakeTask(unknown);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("unknown task 'peg_in_hole_9000'"), std::string::npos);

  v1::TaskConfig noise;
  noise.set_action_noise(-0.1);
  EXPECT_FALSE(MakeTask(noise).ok());

  for (int horizon : {1, 33}) {
    v1::TaskConfig h;
    h.mutable_point_insert()->set_horizon(horizon);
    t = MakeTask(h);
    ASSERT_FALSE(t.ok()) << horizon;
    EXPECT_NE(t.status().message().find("horizon"), std::string::npos) << t.status();
  }
}

TEST(PointInsertTest, TheHoleJumpsOnceByItsDistanceWhenThePegComesNear) {
  v1::TaskConfig config;
  config.mutable_point_insert()->set_obstacle(true);
  config.mutable_point_insert()->set_hole_jump_mm(5.0);
  config.mutable_point_insert()->set_hole_jump_radius_mm(25.0);
  auto task = MakeTask(config);
  ASSERT_TRUE(task.ok()) << task.status();
  for (int seed = 0; seed < 5; ++seed) {
    Env env(task->get(), 0.0);
    auto expert = (*task)->NewExpert();
    Rng rng(11, seed);
    std::vector<float> obs(13), act(3);
    env.Reset(&rng, obs.data());
    expert->Reset(env.task_env(), &rng);
    const float hx = obs[9], hy = obs[10];
    int jumps = 0;
    float last_x = hx, last_y = hy;
    double dist_at_jump = -1;
    StepResult r;
    do {
      const double before = std::hypot(obs[0] - obs[9], obs[1] - obs[10]);
      expert->Act(env.task_env(), act.data());
      r = env.Step(act.data(), &rng, obs.data());
      if (obs[9] != last_x || obs[10] != last_y) {
        ++jumps;
        dist_at_jump = before;
        last_x = obs[9];
        last_y = obs[10];
      }
    } while (!r.done());
    EXPECT_EQ(jumps, 1) << "seed " << seed;
    EXPECT_NEAR(std::hypot(last_x - hx, last_y - hy), 0.005, 1e-6) << "seed " << seed;
    EXPECT_LT(dist_at_jump, 0.025) << "seed " << seed;  // the first step within the radius
    EXPECT_TRUE(r.success) << "seed " << seed << ": the expert follows the hole";
  }
}

TEST(PointInsertTest, HorizonSetsTheChunkLength) {
  v1::TaskConfig config;
  EXPECT_EQ((*MakeTask(config))->spec().horizon, 8);  // the published tasks' H
  config.mutable_point_insert()->set_horizon(16);
  auto t = MakeTask(config);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ((*t)->spec().horizon, 16);
}

// Drives B envs through the action queues with the expert and records every
// observation; the log must not depend on the thread count.
std::vector<float> RunBatched(const Task& task, int threads, int steps) {
  ThreadPool pool(threads);
  BatchedEnvs envs(&task, 6, 42, 0.1, &pool);
  envs.ResetAll();
  std::vector<std::unique_ptr<Expert>> experts;
  for (int i = 0; i < envs.size(); ++i) {
    experts.push_back(task.NewExpert());
    experts[i]->Reset(envs.env(i).task_env(), envs.rng(i));
  }
  std::vector<float> log, act(task.spec().action_dim);
  for (int s = 0; s < steps; ++s) {
    for (int i : envs.NeedsChunk()) {
      // Env i executes i % 3 + 1 actions per "chunk": queues differ per env.
      for (int k = 0; k < i % 3 + 1; ++k) {
        experts[i]->Act(envs.env(i).task_env(), act.data());
        envs.Enqueue(i, act.data(), 1);
      }
    }
    envs.Step();
    for (int i = 0; i < envs.size(); ++i) {
      if (envs.result(i).done()) experts[i]->Reset(envs.env(i).task_env(), envs.rng(i));
      log.insert(log.end(), envs.obs(i), envs.obs(i) + task.spec().obs_dim);
    }
  }
  return log;
}

TEST(PointInsertTest, HoleDriftWandersWithinBoundsAndExpertTracksIt) {
  v1::TaskConfig config;
  config.mutable_point_insert()->set_obstacle(true);
  config.mutable_point_insert()->set_hole_drift_mm(0.5);
  auto task = testing::MustMakeTask(config);
  Env env(task.get(), 0.0);
  std::vector<float> obs(task->spec().obs_dim), act(task->spec().action_dim, 0.0f);
  Rng rng(3, 0);
  env.Reset(&rng, obs.data());
  const float hx = obs[9], hy = obs[10];
  double moved = 0;
  for (int t = 0; t < 100; ++t) {
    env.Step(act.data(), &rng, obs.data());
    moved = std::max<double>(moved, std::hypot(obs[9] - hx, obs[10] - hy));
    EXPECT_LE(std::abs(obs[9] - hx), 0.006 + 1e-6);
    EXPECT_LE(std::abs(obs[10] - hy), 0.006 + 1e-6);
  }
  EXPECT_GT(moved, 0.002);
  int ok = 0;
  for (int s = 0; s < 20; ++s) ok += RunExpert(*task, 0.0, 900 + s).success;
  EXPECT_GE(ok, 19);
}

TEST(BatchedEnvsTest, IdenticalForOneAndTwoThreads) {
  v1::TaskConfig config;
  config.mutable_point_insert()->set_obstacle(true);
  config.mutable_point_insert()->set_hole_drift_mm(0.5);
  auto task = testing::MustMakeTask(config);
  const std::vector<float> a = RunBatched(*task, 1, 150);
  const std::vector<float> b = RunBatched(*task, 2, 150);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
}

TEST(BatchedEnvsTest, QueuesReportWhichEnvsNeedAChunkAndEpisodesAutoReset) {
  v1::TaskConfig config;
  auto task = testing::MustMakeTask(config);
  ThreadPool pool(2);
  BatchedEnvs envs(task.get(), 3, 1, 0.0, &pool);
  envs.ResetAll();
  EXPECT_EQ(envs.NeedsChunk(), (std::vector<int>{0, 1, 2}));
  std::vector<float> zeros(4 * task->spec().action_dim, 0.0f);
  envs.Enqueue(0, zeros.data(), 1);
  envs.Enqueue(1, zeros.data(), 3);
  envs.Enqueue(2, zeros.data(), 2);
  envs.Step();
  EXPECT_EQ(envs.NeedsChunk(), (std::vector<int>{0}));
  EXPECT_EQ(envs.queued(1), 2);
  envs.Enqueue(0, zeros.data(), 4);
  envs.Step();
  EXPECT_EQ(envs.NeedsChunk(), (std::vector<int>{2}));
  EXPECT_EQ(envs.t(0), 2);

  // A zero action never succeeds: the episode truncates at the time limit,
  // clears the queue and starts over with a new first observation.
  v1::TaskConfig short_config;
  short_config.set_max_steps(3);
  auto short_task = testing::MustMakeTask(short_config);
  BatchedEnvs e2(short_task.get(), 1, 9, 0.0, &pool);
  e2.ResetAll();
  std::vector<float> first(e2.obs(0), e2.obs(0) + short_task->spec().obs_dim);
  e2.Enqueue(0, zeros.data(), 4);
  for (int s = 0; s < 3; ++s) e2.Step();
  EXPECT_TRUE(e2.result(0).truncated);
  EXPECT_EQ(e2.episodes_done(0), 1);
  EXPECT_EQ(e2.queued(0), 0);
  EXPECT_EQ(e2.t(0), 0);
  // The new episode's hole differs from the first one (obs 9..10).
  EXPECT_NE(first[9], e2.obs(0)[9]);
  EXPECT_FLOAT_EQ(e2.final_obs(0)[9], first[9]);
}

}  // namespace
}  // namespace dehp::actor
