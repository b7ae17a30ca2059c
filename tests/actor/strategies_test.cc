// Horizon strategies (issue 14): each baseline's rule on planted chunks, and
// the rollout loop on point_insert with a small random policy of the task's
// shape — PolicyStrategy(FixedHorizon) reproduces Rollout step for step, and
// every strategy gives the same episodes on 1 and 2 threads.
#include "actor/strategies.h"

#include <cmath>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "actor/batched_envs.h"
#include "actor/horizon_strategy.h"
#include "actor/rollout.h"
#include "actor/task.h"
#include "common/thread_pool.h"
#include "gtest/gtest.h"
#include "tests/common/diffusion/test_policy.h"

namespace dehp::actor {
namespace {

// --- the rules on planted chunks ---------------------------------------------

TEST(TemporalEnsembleTest, WeightsAreNormalisedAndFavourTheOldest) {
  const std::vector<double> w = TemporalEnsemble::Weights(4, 0.5);
  ASSERT_EQ(w.size(), 4u);
  EXPECT_NEAR(std::accumulate(w.begin(), w.end(), 0.0), 1.0, 1e-12);
  for (int i = 1; i < 4; ++i) EXPECT_NEAR(w[i] / w[i - 1], std::exp(-0.5), 1e-12);
  const std::vector<double> flat = TemporalEnsemble::Weights(3, 0.0);
  for (double x : flat) EXPECT_NEAR(x, 1.0 / 3, 1e-12);
}

// H = 2, A = 1, one env: chunk c_t predicts (c_t[0], c_t[1]) for steps t, t+1.
TEST(TemporalEnsembleTest, AveragesTheOverlappingPredictionsOfTheCurrentStep) {
  const double m = 0.7;
  TemporalEnsemble te(1, 2, 1, m);
  std::vector<std::vector<float>> next;
  std::vector<int> h;
  StrategyInput in;
  in.envs = {0};
  in.queued = {{}};
  in.chunks.resize(1, 2);
  in.t = {0};
  in.chunks << 10, 20;  // predicts 10 at t 0, 20 at t 1
  te.Decide(in, &next, &h);
  ASSERT_EQ(next[0].size(), 1u);
  EXPECT_FLOAT_EQ(next[0][0], 10.0f);  // only one prediction for t 0
  EXPECT_EQ(h[0], 1);
  in.t = {1};
  in.chunks << 30, 40;  // predicts 30 at t 1
  te.Decide(in, &next, &h);
  const std::vector<double> w = TemporalEnsemble::Weights(2, m);
  EXPECT_NEAR(next[0][0], w[0] * 20 + w[1] * 30, 1e-4);  // oldest (20) weighted most
  in.t = {2};
  in.chunks << 50, 60;  // the t-0 chunk no longer overlaps
  te.Decide(in, &next, &h);
  EXPECT_NEAR(next[0][0], w[0] * 40 + w[1] * 50, 1e-4);
  in.t = {0};  // a new episode forgets the old chunks
  in.chunks << 7, 8;
  te.Decide(in, &next, &h);
  EXPECT_FLOAT_EQ(next[0][0], 7.0f);
}

TEST(SimilaritySwitchTest, Cosine) {
  const float a[] = {1, 0, 0}, b[] = {0, 2, 0}, c[] = {-3, 0, 0}, z[] = {0, 0, 0};
  EXPECT_NEAR(SimilaritySwitch::Cosine(a, a, 3), 1.0, 1e-12);
  EXPECT_NEAR(SimilaritySwitch::Cosine(a, b, 3), 0.0, 1e-12);
  EXPECT_NEAR(SimilaritySwitch::Cosine(a, c, 3), -1.0, 1e-12);
  EXPECT_NEAR(SimilaritySwitch::Cosine(z, z, 3), 1.0, 1e-12);
  EXPECT_NEAR(SimilaritySwitch::Cosine(a, z, 3), 0.0, 1e-12);
}

// Identity normaliser on [-1, 1]; H = 3, A = 2.
TEST(SimilaritySwitchTest, KeepsASimilarChunkAndSwitchesOnADissimilarOne) {
  absl::StatusOr<diffusion::MinMaxNormalizer> norm =
      diffusion::MinMaxNormalizer::Create({-1, -1}, {1, 1});
  ASSERT_TRUE(norm.ok());
  SimilaritySwitch s(&*norm, 3, 2, 0.5);
  EXPECT_TRUE(s.Replan(0, 2, 0));  // samples at every step
  StrategyInput in;
  in.envs = {0, 1, 2};
  in.t = {5, 5, 5};
  in.chunks.resize(3, 6);
  in.chunks << 0.5f, 0.5f, 0.4f, 0.4f, 0.3f, 0.3f,  // same direction as env 0's queue
      -0.5f, -0.5f, -0.4f, -0.4f, 0.9f, 0.9f,       // opposed to env 1's queue
      0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f;           // env 2 has nothing queued
  in.chunks_n = in.chunks;
  in.queued = {{0.5f, 0.5f, 0.4f, 0.4f}, {0.5f, 0.5f, 0.4f, 0.4f}, {}};
  std::vector<std::vector<float>> next;
  std::vector<int> h;
  s.Decide(in, &next, &h);
  EXPECT_EQ(next[0], in.queued[0]);  // kept
  EXPECT_EQ(h[0], 0);
  EXPECT_EQ(h[1], 3);  // switched to the whole new chunk
  EXPECT_EQ(next[1], std::vector<float>(in.chunks.row(1).data(), in.chunks.row(1).data() + 6));
  EXPECT_EQ(h[2], 3);  // an exhausted queue is always refilled
}

// N = 4 samples, H = 4, A = 1: they agree on steps 0 and 1 and spread from 2.
TEST(EntropyCutTest, CutsWhereTheSamplesSpreadAndExecutesTheMostTypical) {
  nn::MatrixF c(5, 4);          // row 0 is another env's
  c << 9, 9, 9, 9,              //
      0.0f, 0.1f, 0.9f, -0.9f,  //
      0.0f, 0.1f, -0.9f, 0.9f,  //
      0.0f, 0.1f, 0.0f, 0.0f,   //
      0.3f, 0.1f, 0.5f, 0.5f;   // off the mean at step 0
  int chosen = -1;
  EXPECT_EQ(EntropyCut::Cut(c, 1, 4, 4, 1, 0.2, &chosen), 2);
  EXPECT_NE(chosen, 3);  // the outlier at step 0 is not the typical sample
  // with a loose threshold nothing spreads enough: the whole chunk
  EXPECT_EQ(EntropyCut::Cut(c, 1, 4, 4, 1, 5.0, &chosen), 4);
  EXPECT_EQ(chosen, 2);  // nearest the mean over all four steps
  // step 0 never cuts: at least one action
  nn::MatrixF wide(2, 2);
  wide << -1, 0, 1, 0;
  EXPECT_EQ(EntropyCut::Cut(wide, 0, 2, 2, 1, 0.1, &chosen), 2);
}

TEST(QueueThresholdTest, ReplansAtTheThresholdAndBlendsTheOverlap) {
  QueueThreshold q(8, 1, 0.25);  // threshold 2 of H = 8
  EXPECT_FALSE(q.Replan(0, 3, 0));
  EXPECT_TRUE(q.Replan(0, 2, 0));
  EXPECT_TRUE(q.Replan(0, 0, 0));
  StrategyInput in;
  in.envs = {0};
  in.t = {6};
  in.chunks.resize(1, 8);
  in.chunks << 1, 1, 1, 1, 1, 1, 1, 1;
  in.queued = {{0, 2}};
  std::vector<std::vector<float>> next;
  std::vector<int> h;
  q.Decide(in, &next, &h);
  ASSERT_EQ(next[0].size(), 8u);
  EXPECT_FLOAT_EQ(next[0][0], 0.7f);
  EXPECT_FLOAT_EQ(next[0][1], 0.3f * 2 + 0.7f);
  for (int i = 2; i < 8; ++i) EXPECT_FLOAT_EQ(next[0][i], 1.0f);
}

TEST(SeamBlendTest, ExecutesTheChosenHOfAChunkBlendedWithThePreviousOne) {
  SeamBlend sb(std::make_unique<FixedHorizon>(3), 2, 8, 1, 0.3);  // 2 envs, H = 8, A = 1
  EXPECT_FALSE(sb.Replan(1, 1, 0));  // no chunk yet: only an empty queue decides
  StrategyInput in;
  in.envs = {1};
  in.t = {0};
  in.chunks.resize(1, 8);
  in.chunks << 1, 2, 3, 4, 5, 6, 7, 8;
  in.chunks_n = in.chunks;
  in.obs_n.resize(1, 1);
  in.queued = {{}};
  in.rngs = {nullptr};
  std::vector<std::vector<float>> next;
  std::vector<int> h;
  sb.Decide(in, &next, &h);
  ASSERT_EQ(next[0].size(), 8u);  // the whole chunk is queued, unblended at the start
  EXPECT_EQ(h[0], 3);
  for (int i = 0; i < 8; ++i) EXPECT_FLOAT_EQ(next[0][i], i + 1.0f);
  EXPECT_FALSE(sb.Replan(1, 6, 0));  // 2 of the 3 run
  EXPECT_TRUE(sb.Replan(1, 5, 0));   // the 3 ran: the 5 predictions left blend in
  EXPECT_FALSE(sb.Replan(0, 5, 0));  // env 0 has its own state
  in.chunks << 10, 10, 10, 10, 10, 10, 10, 10;
  in.queued = {{4, 5, 6, 7, 8}};
  sb.Decide(in, &next, &h);
  ASSERT_EQ(next[0].size(), 8u);
  for (int i = 0; i < 5; ++i) EXPECT_FLOAT_EQ(next[0][i], 0.3f * (i + 4) + 0.7f * 10) << i;
  for (int i = 5; i < 8; ++i) EXPECT_FLOAT_EQ(next[0][i], 10.0f) << i;
}

// H = 4, A = 1, h = 2, N = 3 strong samples and 3 weak ones.
TEST(BidTest, PrefersTheSampleCoherentWithThePreviousChunk) {
  nn::MatrixF strong(3, 4), weak(3, 4);
  strong << 0, 0, 0, 0,  //
      1, 1, 1, 1,        //
      0.5f, 0.5f, 0.5f, 0.5f;
  weak.setConstant(0.5f);
  const float prev[] = {9, 9, 1, 1};  // its unexecuted steps 2, 3 predicted 1, 1
  EXPECT_EQ(Bid::Select(strong, 0, weak, 0, 3, prev, 2, 4, 1, 0.9), 1);
  const float prev0[] = {9, 9, 0, 0};
  EXPECT_EQ(Bid::Select(strong, 0, weak, 0, 3, prev0, 2, 4, 1, 0.9), 0);
}

TEST(BidTest, ForwardContrastAvoidsTheWeakPolicysMode) {
  // Without a previous chunk. H = 2, A = 1: samples 1 and 2 sit where the
  // weak policy's samples lie, sample 0 a little away from them.
  nn::MatrixF strong(3, 2), weak(3, 2);
  strong << 0, 0,  //
      0.1f, 0.1f,  //
      0.1f, 0.1f;
  weak.setConstant(0.1f);
  EXPECT_EQ(Bid::Select(strong, 0, weak, 0, 3, nullptr, 1, 2, 1, 1.0), 0);
  // H = 1, A = 2, the weak samples far off and equally far from all three:
  // the most central strong sample wins.
  nn::MatrixF strong2(3, 2), weak2(3, 2);
  strong2 << 0, 0,  //
      0.1f, 0,      //
      0.1f, 0;
  for (int i = 0; i < 3; ++i) weak2.row(i) << 0.05f, 100.0f;
  EXPECT_EQ(Bid::Select(strong2, 0, weak2, 0, 3, nullptr, 1, 1, 2, 1.0), 1);
}

// --- the rollout loop on point_insert -------------------------------------------

std::unique_ptr<Task> PointInsert() {
  v1::TaskConfig config;
  config.mutable_point_insert();
  absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
  EXPECT_TRUE(task.ok()) << task.status();
  return std::move(*task);
}

// A small random policy of the task's shape (with a small time dim and MLP).
std::unique_ptr<diffusion::DiffusionPolicy> PolicyFor(const TaskSpec& spec, uint64_t seed) {
  return diffusion::MakeTestPolicy(spec.obs_dim, spec.action_dim, spec.horizon, seed);
}

struct Trace {
  std::vector<float> obs;     // every env's observation after every step
  std::vector<int> episodes;  // env, length, stages, calls of each finished episode
  bool operator==(const Trace& o) const { return obs == o.obs && episodes == o.episodes; }
};

void Record(const BatchedEnvs& envs, const std::vector<EpisodeSummary>& done, size_t from,
            Trace* trace) {
  for (int i = 0; i < envs.size(); ++i) {
    trace->obs.insert(trace->obs.end(), envs.obs(i), envs.obs(i) + envs.spec().obs_dim);
  }
  for (size_t k = from; k < done.size(); ++k) {
    const EpisodeSummary& e = done[k];
    trace->episodes.insert(trace->episodes.end(), {e.env, e.length, e.stages_done, e.decisions});
  }
}

constexpr int kEnvs = 3, kSteps = 260;
constexpr uint64_t kSeed = 77;

Trace RunRollout(const Task& task, const diffusion::DiffusionPolicy& policy, int h, int threads) {
  ThreadPool pool(threads);
  BatchedEnvs envs(&task, kEnvs, kSeed, 0.1, &pool);
  Rollout rollout(&envs, &policy, &pool, kSeed, 0.99);
  FixedHorizon fixed(h);
  rollout.Reset();
  Trace trace;
  std::vector<ChunkTransition> transitions;
  std::vector<EpisodeSummary> done;
  for (int s = 0; s < kSteps; ++s) {
    const size_t before = done.size();
    rollout.Step(&fixed, &transitions, &done);
    Record(envs, done, before, &trace);
  }
  return trace;
}

using Factory = std::function<std::unique_ptr<HorizonStrategy>(ThreadPool*)>;

Trace RunStrategy(const Task& task, const diffusion::DiffusionPolicy& policy, const Factory& make,
                  int threads, int64_t* decisions = nullptr) {
  ThreadPool pool(threads);
  BatchedEnvs envs(&task, kEnvs, kSeed, 0.1, &pool);
  std::unique_ptr<HorizonStrategy> strategy = make(&pool);
  StrategyRollout rollout(&envs, &policy, &pool, kSeed, strategy.get());
  rollout.Reset();
  Trace trace;
  std::vector<EpisodeSummary> done;
  for (int s = 0; s < kSteps; ++s) {
    const size_t before = done.size();
    rollout.Step(&done);
    Record(envs, done, before, &trace);
  }
  if (decisions != nullptr) *decisions = rollout.decisions();
  return trace;
}

class StrategyRolloutTest : public ::testing::Test {
 protected:
  void SetUp() override {
    task_ = PointInsert();
    policy_ = PolicyFor(task_->spec(), 5);
    weak_ = PolicyFor(task_->spec(), 6);
  }
  std::unique_ptr<Task> task_;
  std::unique_ptr<diffusion::DiffusionPolicy> policy_, weak_;
};

TEST_F(StrategyRolloutTest, FixedHorizonThroughTheStrategyLoopIsRollout) {
  const int H = task_->spec().horizon, A = task_->spec().action_dim;
  for (int h : {1, 3, H}) {
    const Factory fixed = [&](ThreadPool*) {
      return std::make_unique<PolicyStrategy>("fixed", std::make_unique<FixedHorizon>(h), H, A);
    };
    const Trace want = RunRollout(*task_, *policy_, h, 1);
    ASSERT_FALSE(want.episodes.empty()) << "the test should see episodes end";
    EXPECT_TRUE(RunStrategy(*task_, *policy_, fixed, 1) == want) << "h " << h;
    EXPECT_TRUE(RunStrategy(*task_, *policy_, fixed, 2) == want) << "h " << h << ", 2 threads";
  }
}

TEST_F(StrategyRolloutTest, EveryStrategyIsTheSameOnOneAndTwoThreads) {
  const TaskSpec& spec = task_->spec();
  const int H = spec.horizon, A = spec.action_dim;
  const diffusion::MinMaxNormalizer* norm = &policy_->action_normalizer();
  const diffusion::DiffusionPolicy* weak = weak_.get();
  struct Case {
    std::string name;
    Factory make;
    int calls_per_decision;
  };
  const std::vector<Case> cases = {
      {"temporal_ensemble",
       [&](ThreadPool*) { return std::make_unique<TemporalEnsemble>(kEnvs, H, A, 0.1); }, 1},
      {"similarity",
       [&](ThreadPool*) { return std::make_unique<SimilaritySwitch>(norm, H, A, 0.9); }, 1},
      {"entropy", [&](ThreadPool*) { return std::make_unique<EntropyCut>(4, H, A, 0.2); }, 4},
      {"queue", [&](ThreadPool*) { return std::make_unique<QueueThreshold>(H, A, 0.5); }, 1},
      {"bid",
       [&](ThreadPool* pool) {
         return std::make_unique<Bid>(weak, pool, kSeed, kEnvs, 4, 3, H, A);
       },
       8},
  };
  for (const Case& c : cases) {
    int64_t decisions1 = 0, decisions2 = 0;
    const Trace one = RunStrategy(*task_, *policy_, c.make, 1, &decisions1);
    const Trace two = RunStrategy(*task_, *policy_, c.make, 2, &decisions2);
    ASSERT_FALSE(one.episodes.empty()) << c.name;
    EXPECT_TRUE(one == two) << c.name;
    EXPECT_EQ(decisions1, decisions2) << c.name;
    // The accounting: an episode's calls are its decisions times the
    // strategy's calls per decision.
    for (size_t k = 0; k < one.episodes.size(); k += 4) {
      EXPECT_EQ(one.episodes[k + 3] % c.calls_per_decision, 0) << c.name;
      EXPECT_GT(one.episodes[k + 3], 0) << c.name;
    }
  }
}

TEST_F(StrategyRolloutTest, SeamBlendOnAFixedHIsTheQueueThreshold) {
  // QueueThreshold replans with H - 2 actions queued and blends them 0.3 / 0.7:
  // SeamBlend on a fixed h = 2 with weight 0.3 is the same rule, step for step.
  const int H = task_->spec().horizon, A = task_->spec().action_dim;
  const Factory queue = [&](ThreadPool*) {
    return std::make_unique<QueueThreshold>(H, A, double(H - 2) / H);
  };
  const Factory blend = [&](ThreadPool*) {
    return std::make_unique<SeamBlend>(std::make_unique<FixedHorizon>(2), kEnvs, H, A, 0.3);
  };
  const Factory other = [&](ThreadPool*) {
    return std::make_unique<SeamBlend>(std::make_unique<FixedHorizon>(2), kEnvs, H, A, 0.6);
  };
  const Trace want = RunStrategy(*task_, *policy_, queue, 1);
  ASSERT_FALSE(want.episodes.empty());
  EXPECT_TRUE(RunStrategy(*task_, *policy_, blend, 1) == want);
  EXPECT_TRUE(RunStrategy(*task_, *policy_, blend, 2) == want);
  EXPECT_FALSE(RunStrategy(*task_, *policy_, other, 1) == want);  // the weight matters
  const Trace unblended = RunRollout(*task_, *policy_, 2, 1);
  EXPECT_FALSE(unblended == want);  // and the blend does: it is not fixed h = 2
}

TEST_F(StrategyRolloutTest, TemporalEnsemblingDecidesEveryStep) {
  const TaskSpec& spec = task_->spec();
  int64_t decisions = 0;
  const Factory te = [&](ThreadPool*) {
    return std::make_unique<TemporalEnsemble>(kEnvs, spec.horizon, spec.action_dim, 0.1);
  };
  const Trace t = RunStrategy(*task_, *policy_, te, 1, &decisions);
  EXPECT_EQ(decisions, int64_t{kEnvs} * kSteps);
  for (size_t k = 0; k < t.episodes.size(); k += 4) EXPECT_EQ(t.episodes[k + 3], t.episodes[k + 1]);
}

}  // namespace
}  // namespace dehp::actor
