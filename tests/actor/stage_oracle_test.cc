// The stage oracle (actor/stage_oracle.h) and the stage progress that
// StrategyRollout hands every strategy: the rule on hand-made input; with one
// h it is fixed h, episode for episode; and on bimanual_insertion, driven by
// the task's expert so that episodes pass their stages, the rollout tells the
// strategy each env's progress at every Replan and Decide, the oracle replans
// exactly when a stage changes under a running chunk, and all of it is the
// same on 1 and 2 threads.
#include "actor/stage_oracle.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "actor/batched_envs.h"
#include "actor/horizon_strategy.h"
#include "actor/rollout.h"
#include "actor/task.h"
#include "common/rng.h"
#include "common/thread_pool.h"
#include "tests/common/diffusion/test_policy.h"

namespace dehp::actor {
namespace {

std::unique_ptr<Task> MakeNamedTask(const std::string& name) {
  v1::TaskConfig config;
  config.set_name(name);
  if (name == "bimanual_insertion") config.mutable_bimanual_insertion();
  absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
  EXPECT_TRUE(task.ok()) << task.status();
  return std::move(*task);
}

// H = 8, A = 2; a list of three, one h over H (clamped).
TEST(StageOracleTest, ExecutesEachStagesHAndReplansWhenTheStageChanges) {
  StageOracle o({6, 2, 20}, 8, 2);
  EXPECT_EQ(o.HFor(0), 6);
  EXPECT_EQ(o.HFor(1), 2);
  EXPECT_EQ(o.HFor(2), 8);
  EXPECT_EQ(o.HFor(3), 8);          // past the list: its last entry
  EXPECT_FALSE(o.Replan(4, 3, 1));  // no chunk chosen yet for env 4
  StrategyInput in;
  in.envs = {0, 4, 5};
  in.t = {0, 9, 30};
  in.stages_done = {1, 0, 2};
  in.chunks.resize(3, 16);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 16; ++c) in.chunks(r, c) = static_cast<float>(100 * r + c);
  }
  in.queued.resize(3);
  std::vector<std::vector<float>> next;
  std::vector<int> h;
  o.Decide(in, &next, &h);
  EXPECT_EQ(h, (std::vector<int>{2, 6, 8}));
  ASSERT_EQ(next.size(), 3u);
  for (int r = 0; r < 3; ++r) {
    ASSERT_EQ(next[r].size(), static_cast<size_t>(2 * h[r])) << r;
    for (size_t c = 0; c < next[r].size(); ++c) {
      EXPECT_EQ(next[r][c], static_cast<float>(100 * r + c)) << r;
    }
  }
  // each env replans once its progress differs from its chunk's
  EXPECT_FALSE(o.Replan(0, 1, 1));
  EXPECT_TRUE(o.Replan(0, 1, 2));
  EXPECT_FALSE(o.Replan(4, 5, 0));
  EXPECT_TRUE(o.Replan(4, 5, 1));
  EXPECT_FALSE(o.Replan(5, 7, 2));
  EXPECT_FALSE(o.Replan(1, 3, 1));  // an env that never decided
}

// The streams are Rollout's (horizon_strategy.h), so with one h the oracle
// gives fixed h's episodes exactly, on any thread count.
TEST(StageOracleTest, WithOneHItIsFixedH) {
  const std::unique_ptr<Task> task = MakeNamedTask("point_insert");
  const TaskSpec& spec = task->spec();
  const std::unique_ptr<diffusion::DiffusionPolicy> policy =
      diffusion::MakeTestPolicy(spec.obs_dim, spec.action_dim, spec.horizon, 5);
  auto run = [&](HorizonStrategy* strategy, HorizonPolicy* fixed, int threads) {
    ThreadPool pool(threads);
    BatchedEnvs envs(task.get(), 3, 77, 0.1, &pool);
    std::vector<EpisodeSummary> done;
    std::vector<float> obs;
    if (strategy != nullptr) {
      StrategyRollout r(&envs, policy.get(), &pool, 77, strategy);
      r.Reset();
      for (int s = 0; s < 260; ++s) {
        r.Step(&done);
        obs.insert(obs.end(), envs.obs(0), envs.obs(0) + spec.obs_dim);
      }
    } else {
      Rollout r(&envs, policy.get(), &pool, 77, 0.99);
      r.Reset();
      std::vector<ChunkTransition> transitions;
      for (int s = 0; s < 260; ++s) {
        r.Step(fixed, &transitions, &done);
        obs.insert(obs.end(), envs.obs(0), envs.obs(0) + spec.obs_dim);
      }
    }
    std::vector<int> ep;
    for (const EpisodeSummary& e : done) ep.insert(ep.end(), {e.env, e.length, e.decisions});
    EXPECT_FALSE(ep.empty());
    return std::make_pair(obs, ep);
  };
  for (int h : {2, spec.horizon}) {
    FixedHorizon fixed(h);
    StageOracle oracle({h}, spec.horizon, spec.action_dim);
    EXPECT_TRUE(run(&oracle, nullptr, 2) == run(nullptr, &fixed, 1)) << "h " << h;
  }
}

// Wraps a StageOracle: its decisions, with the expert's action in place of
// the chunk's (held for the chunk's h steps), so that episodes pass their
// stages; records what the rollout tells it and what the env says.
class ExpertDriven : public HorizonStrategy {
 public:
  ExpertDriven(const Task& task, const BatchedEnvs* envs, std::vector<int> hs)
      : envs_(envs), oracle_(hs, task.spec().horizon, task.spec().action_dim), rng_(5, 0) {
    for (int i = 0; i < envs->size(); ++i) experts_.push_back(task.NewExpert());
    chunk_stage_.assign(envs->size(), -1);
  }
  std::string name() const override { return "expert_driven"; }
  bool Replan(int env, int queued, int stages_done) const override {
    replan_told.push_back(stages_done);
    replan_actual.push_back(envs_->env(env).task_env().StagesDone());
    return oracle_.Replan(env, queued, stages_done);
  }
  void Decide(const StrategyInput& in, std::vector<std::vector<float>>* next,
              std::vector<int>* chosen_h) override {
    oracle_.Decide(in, next, chosen_h);
    const size_t A = envs_->spec().action_dim;
    for (size_t k = 0; k < in.envs.size(); ++k) {
      const int i = in.envs[k];
      const TaskEnv& env = envs_->env(i).task_env();
      if (in.t[k] == 0) {
        if (max_stage_[i] > 0) ++resets_after_progress;
        max_stage_[i] = 0;
        experts_[i]->Reset(env, &rng_);
      }
      told.push_back(in.stages_done[k]);
      actual.push_back(env.StagesDone());
      if (i != static_cast<int>(k) && in.stages_done[k] > 0) ++remapped_with_progress;
      max_stage_[i] = std::max(max_stage_[i], in.stages_done[k]);
      if (!in.queued[k].empty()) {
        ++early;
        // an early decision: only because the stage moved under the chunk
        EXPECT_NE(in.stages_done[k], chunk_stage_[i]) << "env " << i << " t " << in.t[k];
      }
      EXPECT_EQ((*chosen_h)[k], oracle_.HFor(in.stages_done[k]));
      chunk_stage_[i] = in.stages_done[k];
      std::vector<float>& q = (*next)[k];
      ASSERT_EQ(q.size(), A * (*chosen_h)[k]);
      experts_[i]->Act(env, q.data());
      for (size_t r = 1; r * A < q.size(); ++r) std::copy_n(q.begin(), A, q.begin() + r * A);
    }
  }
  std::vector<int> told, actual;
  mutable std::vector<int> replan_told, replan_actual;
  int early = 0, resets_after_progress = 0, remapped_with_progress = 0;

 private:
  const BatchedEnvs* envs_;
  StageOracle oracle_;
  std::vector<std::unique_ptr<Expert>> experts_;
  Rng rng_;
  std::vector<int> chunk_stage_;
  std::vector<int> max_stage_ = std::vector<int>(8, 0);
};

TEST(StageProgressTest, TheRolloutTellsEachEnvsStagesAndTheOracleReplansOnAChange) {
  const std::unique_ptr<Task> task = MakeNamedTask("bimanual_insertion");
  ASSERT_EQ(task->spec().num_stages, 3);
  const TaskSpec& spec = task->spec();
  const std::unique_ptr<diffusion::DiffusionPolicy> policy =
      diffusion::MakeTestPolicy(spec.obs_dim, spec.action_dim, spec.horizon, 5);
  std::vector<std::vector<int>> runs;
  for (int threads : {1, 2}) {
    ThreadPool pool(threads);
    BatchedEnvs envs(task.get(), 3, 11, 0.0, &pool);
    ExpertDriven spy(*task, &envs, {1, 2, 1});
    StrategyRollout rollout(&envs, policy.get(), &pool, 11, &spy);
    rollout.Reset();
    std::vector<EpisodeSummary> done;
    for (int s = 0; s < 500; ++s) rollout.Step(&done);
    ASSERT_FALSE(done.empty());
    EXPECT_EQ(spy.told, spy.actual);
    EXPECT_EQ(spy.replan_told, spy.replan_actual);
    ASSERT_FALSE(spy.actual.empty());
    // the conditions that let the checks above bite: episodes got past their
    // second stage while deciding, an env decided afresh after an episode
    // with progress ended, a deciding env sat in another row than its index,
    // and stages moved under running chunks
    EXPECT_GE(*std::max_element(spy.actual.begin(), spy.actual.end()), 2);
    EXPECT_GT(spy.resets_after_progress, 0);
    EXPECT_GT(spy.remapped_with_progress, 0);
    EXPECT_GT(spy.early, 0);
    std::vector<int> trace = spy.told;
    for (const EpisodeSummary& e : done)
      trace.insert(trace.end(), {e.env, e.length, e.stages_done});
    runs.push_back(trace);
  }
  EXPECT_EQ(runs[0], runs[1]);
}

}  // namespace
}  // namespace dehp::actor
