// Rollout and StrategyRollout (actor/rollout.h, actor/horizon_strategy.h) on a
// toy task whose episode ends at a step it draws at reset, so every expected
// chunk boundary, cut and reward is known in advance:
//   - only the chunk an episode ends in runs fewer than h actions, and the
//     chunks of an episode tile its steps;
//   - R_k is the success reward discounted by its step within the chunk;
//   - after an auto-reset the closing transition keeps the final observation;
//   - the same seed gives the same transitions for 1 and 2 threads;
//   - a strategy that queues an out-of-range number of actions stops the run.
#include "actor/rollout.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "actor/batched_envs.h"
#include "actor/horizon_strategy.h"
#include "actor/mujoco_util.h"
#include "actor/task.h"
#include "common/rng.h"
#include "common/thread_pool.h"
#include "tests/common/diffusion/test_policy.h"

namespace dehp::actor {
namespace {

constexpr int kH = 4;
constexpr int kMaxSteps = 12;

// obs = (t / 100, the episode's end step / 100). The episode succeeds (its
// only stage done) at the drawn step in 3..11, or, when it draws 0, runs into
// the time limit.
class CountdownTask : public Task {
 public:
  CountdownTask() {
    spec_.name = "countdown";
    spec_.obs_dim = 2;
    spec_.action_dim = 1;
    spec_.horizon = kH;
    spec_.max_steps = kMaxSteps;
    spec_.num_stages = 1;
    spec_.control_dt = 0.04;
    spec_.obs_keys = {{"countdown", 2}};
    auto model = LoadModelFromXml("countdown", "<mujoco><worldbody/></mujoco>");
    EXPECT_TRUE(model.ok()) << model.status();
    model_ = std::move(*model);
  }
  const TaskSpec& spec() const override { return spec_; }
  const mjModel* model() const override { return model_.get(); }
  const v1::TaskConfig& config() const override { return config_; }
  std::unique_ptr<TaskEnv> NewEnv() const override { return std::make_unique<CountdownEnv>(this); }
  std::unique_ptr<Expert> NewExpert() const override { return nullptr; }

 private:
  class CountdownEnv : public TaskEnv {
   public:
    explicit CountdownEnv(const CountdownTask* task) : d_(mj_makeData(task->model())) {}
    void Reset(Rng* rng) override {
      t_ = 0;
      const int draw = static_cast<int>(rng->UniformInt(10));
      end_ = draw == 0 ? 0 : 2 + draw;  // 0 (time limit) or 3..11
    }
    void Observe(float* obs) const override {
      obs[0] = static_cast<float>(t_) / 100.0f;
      obs[1] = static_cast<float>(end_) / 100.0f;
    }
    void Control(const float*) override { ++t_; }
    int StagesDone() const override { return end_ > 0 && t_ >= end_ ? 1 : 0; }
    const mjData* data() const override { return d_.get(); }

   private:
    MjDataPtr d_;
    int t_ = 0, end_ = 0;
  };
  TaskSpec spec_;
  v1::TaskConfig config_;
  MjModelPtr model_;
};

std::unique_ptr<diffusion::DiffusionPolicy> RandomPolicy(const TaskSpec& spec) {
  return diffusion::MakeTestPolicy(spec.obs_dim, spec.action_dim, spec.horizon, 11);
}

struct Collected {
  std::vector<ChunkTransition> transitions;
  std::vector<EpisodeSummary> episodes;
};

Collected Collect(const Task& task, int threads, int h, double gamma, int steps) {
  auto policy = RandomPolicy(task.spec());
  ThreadPool pool(threads);
  BatchedEnvs envs(&task, 3, 21, 0.0, &pool);
  Rollout rollout(&envs, policy.get(), &pool, 5, gamma);
  FixedHorizon horizon(h);
  rollout.Reset();
  Collected c;
  for (int s = 0; s < steps; ++s) rollout.Step(&horizon, &c.transitions, &c.episodes);
  return c;
}

// Transitions of each finished episode, keyed by (env, episode), in order.
std::map<std::pair<int, int64_t>, std::vector<const ChunkTransition*>> ByEpisode(
    const Collected& c) {
  std::map<std::pair<int, int64_t>, std::vector<const ChunkTransition*>> out;
  for (const ChunkTransition& t : c.transitions) out[{t.env, t.episode}].push_back(&t);
  return out;
}

TEST(RolloutTest, OnlyTheChunkAnEpisodeEndsInIsCutAndChunksTileTheEpisode) {
  CountdownTask task;
  const Collected c = Collect(task, 1, 3, 0.9, 120);
  ASSERT_GE(c.episodes.size(), 20u);
  const auto episodes = ByEpisode(c);
  int cut = 0, whole = 0, finished = 0;
  for (const EpisodeSummary& e : c.episodes) {
    const auto it = episodes.find({e.env, e.episode});
    ASSERT_NE(it, episodes.end()) << "env " << e.env << " episode " << e.episode;
    const std::vector<const ChunkTransition*>& ts = it->second;
    int t = 0;
    for (size_t k = 0; k < ts.size(); ++k) {
      const ChunkTransition& tr = *ts[k];
      EXPECT_EQ(tr.chunk_index, static_cast<int>(k));
      EXPECT_EQ(tr.t_start, t);
      EXPECT_EQ(tr.h, 3);
      const bool last = k + 1 == ts.size();
      EXPECT_EQ(tr.episode_end(), last);
      if (!last) {
        EXPECT_EQ(tr.executed, tr.h);
      } else {
        EXPECT_GE(tr.executed, 1);
        EXPECT_LE(tr.executed, tr.h);
        (tr.executed < tr.h ? cut : whole)++;
      }
      t += tr.executed;
    }
    EXPECT_EQ(t, e.length);  // the chunks cover the episode's steps exactly
    EXPECT_EQ(e.decisions, static_cast<int>(ts.size()));
    ++finished;
  }
  EXPECT_GT(finished, 0);
  // Episode lengths 3..12 against h = 3: some end inside a chunk, some on its
  // boundary.
  EXPECT_GT(cut, 0);
  EXPECT_GT(whole, 0);
}

TEST(RolloutTest, RkIsTheSuccessRewardDiscountedByItsStepInTheChunk) {
  CountdownTask task;
  const double gamma = 0.8;
  const Collected c = Collect(task, 1, kH, gamma, 120);
  int successes = 0, truncations = 0;
  for (const ChunkTransition& t : c.transitions) {
    if (t.terminated) {
      // Success on the chunk's last executed step: gamma^(executed - 1).
      EXPECT_NEAR(t.reward, std::pow(gamma, t.executed - 1), 1e-12) << "executed " << t.executed;
      EXPECT_EQ(t.stages_done, 1);
      EXPECT_FALSE(t.truncated);
      ++successes;
    } else {
      EXPECT_EQ(t.reward, 0.0);
      if (t.truncated) {
        EXPECT_EQ(t.t_start + t.executed, kMaxSteps);
        ++truncations;
      }
    }
  }
  EXPECT_GT(successes, 5);
  EXPECT_GT(truncations, 0);
}

TEST(RolloutTest, AnAutoResetKeepsTheFinalObservationInTheClosingTransition) {
  CountdownTask task;
  const Collected c = Collect(task, 1, kH, 0.9, 120);
  int checked = 0;
  for (const ChunkTransition& t : c.transitions) {
    ASSERT_EQ(t.next_obs.size(), 2u);
    if (t.episode_end()) {
      // The episode's own last state (its step count, its end), not the next
      // episode's first observation (t = 0).
      EXPECT_FLOAT_EQ(t.next_obs[0], static_cast<float>(t.t_start + t.executed) / 100.0f);
      EXPECT_FLOAT_EQ(t.next_obs[1], t.obs[1]);
      ++checked;
    } else {
      EXPECT_FLOAT_EQ(t.next_obs[0], static_cast<float>(t.t_start + t.executed) / 100.0f);
    }
  }
  EXPECT_GT(checked, 10);
}

TEST(RolloutTest, SameTransitionsForOneAndTwoThreads) {
  CountdownTask task;
  const Collected a = Collect(task, 1, 2, 0.9, 80);
  const Collected b = Collect(task, 2, 2, 0.9, 80);
  ASSERT_EQ(a.transitions.size(), b.transitions.size());
  ASSERT_GT(a.transitions.size(), 50u);
  for (size_t i = 0; i < a.transitions.size(); ++i) {
    const ChunkTransition &x = a.transitions[i], &y = b.transitions[i];
    ASSERT_EQ(x.env, y.env) << i;
    ASSERT_EQ(x.t_start, y.t_start) << i;
    ASSERT_EQ(x.executed, y.executed) << i;
    ASSERT_EQ(x.chunk_n, y.chunk_n) << i;  // the sampled chunk, bit for bit
    ASSERT_EQ(x.reward, y.reward) << i;
  }
}

// Queues no action at all: a bug the rollout must not paper over by clamping.
class EmptyQueueStrategy : public HorizonStrategy {
 public:
  std::string name() const override { return "empty"; }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override {
    next->assign(in.envs.size(), {});
    chosen_h->assign(in.envs.size(), 0);
  }
};

// Queues H + 1 actions.
class OverlongQueueStrategy : public EmptyQueueStrategy {
 public:
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override {
    next->assign(in.envs.size(), std::vector<float>(kH + 1, 0.0f));
    chosen_h->assign(in.envs.size(), kH + 1);
  }
};

TEST(RolloutDeathTest, AStrategyQueuingOutOfRangeActionsStopsTheRun) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  CountdownTask task;
  auto policy = RandomPolicy(task.spec());
  auto run = [&](HorizonStrategy* strategy) {
    ThreadPool pool(1);
    BatchedEnvs envs(&task, 2, 1, 0.0, &pool);
    StrategyRollout rollout(&envs, policy.get(), &pool, 1, strategy);
    rollout.Reset();
    std::vector<EpisodeSummary> episodes;
    rollout.Step(&episodes);
  };
  EmptyQueueStrategy empty;
  EXPECT_DEATH(run(&empty), "strategy empty queued 0 values");
  OverlongQueueStrategy overlong;
  EXPECT_DEATH(run(&overlong), "queued 5 values");
}

}  // namespace
}  // namespace dehp::actor
