// DehpActor against a whole learner in this process (service, buffer,
// training loop; tests/learner/service/in_process_learner.h) on point_insert
// with a small random base policy: the actor registers, collects, streams
// and follows the learner's versions until the run is done, in sync and in
// async mode; and the same seeds give the same learned head.
#include "actor/client/dehp_actor.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "actor/client/learner_client.h"
#include "actor/task.h"
#include "common/dehp/train_config.h"
#include "common/rng.h"
#include "common/thread_pool.h"
#include "learner/dehp_learner.h"
#include "tests/common/diffusion/test_policy.h"
#include "tests/learner/service/in_process_learner.h"

namespace dehp::actor {
namespace {

constexpr uint32_t kPolicyCrc = 0xC0FFEE;

std::unique_ptr<Task> PointInsert() {
  v1::TaskConfig config;
  config.mutable_point_insert();
  absl::StatusOr<std::unique_ptr<Task>> task = MakeTask(config);
  EXPECT_TRUE(task.ok()) << task.status();
  return std::move(*task);
}

std::unique_ptr<diffusion::DiffusionPolicy> RandomPolicy(const TaskSpec& spec) {
  return diffusion::MakeTestPolicy(spec.obs_dim, spec.action_dim, spec.horizon, 3);
}

v1::TrainConfig TinyRun() {
  v1::TrainConfig tc;
  tc.set_envs(4);
  tc.set_steps_per_env(24);
  tc.set_iterations(3);
  tc.set_eval_every(-1);
  tc.set_checkpoint_every(100);
  tc.set_seed(5);
  tc.mutable_head()->add_hidden_dims(16);
  tc.mutable_critic()->add_hidden_dims(16);
  tc.mutable_ppo()->set_minibatch_size(16);
  tc.mutable_ppo()->set_epochs(1);
  return ResolveTrainConfig(tc);
}

struct RunResult {
  absl::Status actor;
  v1::LearnerStatus status;
  std::shared_ptr<const v1::HeadWeights> weights;  // the last version's
};

// One run of `tc` with one actor; async with max_policy_lag 1 if asked.
RunResult RunOnce(v1::TrainConfig tc, bool async) {
  RunResult r;
  if (async) {
    tc.set_mode(v1::TrainConfig::ASYNC);
    tc.set_max_policy_lag(1);
    tc = ResolveTrainConfig(tc);
  }
  auto task = PointInsert();
  const TaskSpec& spec = task->spec();
  auto policy = RandomPolicy(spec);
  auto dehp = DehpLearner::Create(LearnerSpecFor(spec, tc), policy->obs_normalizer());
  EXPECT_TRUE(dehp.ok()) << dehp.status();
  if (!dehp.ok()) return r;
  // Per process and run: ctest runs these tests in parallel processes.
  static int runs = 0;
  const std::string out =
      absl::StrCat(::testing::TempDir(), "/dehp_actor_inprocess_", getpid(), "_", runs++);
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out);

  service::InProcessLearnerConfig c;
  c.buffer.async = async;
  c.buffer.max_policy_lag = tc.max_policy_lag();
  c.buffer.chunks_per_iteration = async ? 96 : 0;
  c.buffer.envs_per_actor = tc.envs();
  c.service.task = spec.name;
  c.service.shape.obs_dim = spec.obs_dim;
  c.service.shape.action_dim = spec.action_dim;
  c.service.shape.horizon = spec.horizon;
  c.service.shape.envs = tc.envs();
  c.service.shape.num_stages = spec.num_stages;
  c.service.shape.max_steps = spec.max_steps;
  c.service.base_policy_crc32c = kPolicyCrc;
  c.service.train_config = tc;
  c.service.gamma = tc.ppo().gamma();
  c.learner = dehp->get();
  c.loop.train_config = tc;
  c.loop.out_dir = out;
  c.loop.task = spec.name;
  c.loop.num_stages = spec.num_stages;
  c.loop.base_policy_crc32c = kPolicyCrc;
  service::InProcessLearner learner(c);

  DehpActorOptions ao;
  ao.actor_id = "actor-1";
  ao.incarnation = 1;
  ao.base_policy_crc32c = kPolicyCrc;
  ao.batch_size = 32;
  ao.give_up_after = absl::Seconds(30);
  ao.expected_config = tc;
  ThreadPool pool(1);
  DehpActor actor(ao, task.get(), policy.get(), &pool, learner.channel());
  r.actor = actor.Run();
  learner.loop()->Join();
  auto stub = learner.Stub();
  absl::StatusOr<v1::LearnerStatus> st = GetStatus(stub.get(), absl::Seconds(5));
  EXPECT_TRUE(st.ok()) << st.status();
  if (st.ok()) r.status = *st;
  r.weights = learner.publisher()->latest();
  std::filesystem::remove_all(out);
  return r;
}

TEST(DehpActorTest, SyncActorFollowsTheLearnerToTheEndOfTheRun) {
  const v1::TrainConfig tc = TinyRun();
  const RunResult r = RunOnce(tc, /*async=*/false);
  ASSERT_TRUE(r.actor.ok()) << r.actor;
  EXPECT_EQ(r.status.iteration(), tc.iterations());
  EXPECT_TRUE(r.status.training_done());
  EXPECT_GE(r.status.env_steps(), tc.iterations() * tc.envs() * tc.steps_per_env());
  EXPECT_GT(r.status.episodes(), 0);
  EXPECT_EQ(r.status.stale_chunks(), 0);  // sync: every chunk of its own version
  ASSERT_EQ(r.status.actors_size(), 1);
  EXPECT_EQ(r.status.actors(0).actor_id(), "actor-1");
  EXPECT_EQ(r.status.actors(0).last_version(), tc.iterations() - 1);
  ASSERT_NE(r.weights, nullptr);
  EXPECT_EQ(r.weights->version(), tc.iterations());
}

TEST(DehpActorTest, AsyncActorStreamsWithoutWaitingAndEndsWithTheRun) {
  const v1::TrainConfig tc = TinyRun();
  const RunResult r = RunOnce(tc, /*async=*/true);
  ASSERT_TRUE(r.actor.ok()) << r.actor;
  EXPECT_EQ(r.status.iteration(), tc.iterations());
  EXPECT_TRUE(r.status.training_done());
  EXPECT_EQ(r.status.mode(), "async");
  EXPECT_GE(r.status.chunks(), tc.iterations() * 96);
  // Only lags 0 and 1 were learned from (max_policy_lag 1).
  ASSERT_GE(r.status.used_lag_histogram_size(), 1);
  for (int lag = 2; lag < r.status.used_lag_histogram_size(); ++lag) {
    EXPECT_EQ(r.status.used_lag_histogram(lag), 0) << "lag " << lag;
  }
}

// The weights' bytes without their publication time.
std::string HeadBytes(v1::HeadWeights w) {
  w.clear_published_unix_micros();
  return w.SerializeAsString();
}

TEST(DehpActorTest, TheSameSeedsGiveTheSameLearnedHeadInSyncMode) {
  const v1::TrainConfig tc = TinyRun();
  const RunResult a = RunOnce(tc, false), b = RunOnce(tc, false);
  ASSERT_TRUE(a.actor.ok() && b.actor.ok()) << a.actor << " / " << b.actor;
  ASSERT_NE(a.weights, nullptr);
  ASSERT_NE(b.weights, nullptr);
  EXPECT_EQ(HeadBytes(*a.weights), HeadBytes(*b.weights));
  EXPECT_EQ(a.status.env_steps(), b.status.env_steps());
  EXPECT_DOUBLE_EQ(a.status.policy_loss(), b.status.policy_loss());
  // And another run seed changes it (the comparison above can fail).
  v1::TrainConfig other = tc;
  other.set_seed(6);
  const RunResult c = RunOnce(other, false);
  ASSERT_TRUE(c.actor.ok()) << c.actor;
  EXPECT_NE(HeadBytes(*a.weights), HeadBytes(*c.weights));
}

}  // namespace
}  // namespace dehp::actor
