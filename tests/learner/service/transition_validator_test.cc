#include "learner/service/transition_validator.h"

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "common/dehp/transition_codec.h"
#include "gtest/gtest.h"

namespace dehp::service {
namespace {

TransitionShape SmallShape() {
  TransitionShape s;
  s.obs_dim = 3;
  s.action_dim = 2;
  s.horizon = 4;
  s.envs = 2;
  return s;
}
const TransitionShape kShape = SmallShape();

v1::TransitionBatch OneGoodTransition() {
  v1::TransitionBatch b;
  b.set_sequence(7);
  v1::ChunkTransitionProto* t = b.add_transitions();
  for (int i = 0; i < 3; ++i) t->add_obs(0.5f), t->add_next_obs(0.25f);
  for (int i = 0; i < 8; ++i) t->add_chunk(0.1f);
  t->set_h(2);
  t->set_executed(2);
  t->set_logp_old(-1.2);
  t->set_env_id(1);
  t->set_policy_version(3);
  return b;
}

TEST(TransitionValidatorTest, AcceptsAWellFormedBatch) {
  EXPECT_TRUE(ValidateBatch(OneGoodTransition(), kShape, 3).ok());
}

TEST(TransitionValidatorTest, RefusesWrongObsWidthNamingTheTransition) {
  v1::TransitionBatch b = OneGoodTransition();
  b.mutable_transitions(0)->add_obs(1.0f);
  const absl::Status s = ValidateBatch(b, kShape, 3);
  EXPECT_TRUE(absl::IsInvalidArgument(s));
  EXPECT_NE(s.message().find("batch 7, transition 0: obs has 4 floats"), std::string::npos) << s;
}

TEST(TransitionValidatorTest, RefusesHorizonsOutsideOneToH) {
  for (int h : {0, 5}) {
    v1::TransitionBatch b = OneGoodTransition();
    b.mutable_transitions(0)->set_h(h);
    EXPECT_TRUE(absl::IsInvalidArgument(ValidateBatch(b, kShape, 3))) << h;
  }
}

TEST(TransitionValidatorTest, RefusesExecutedBeyondH) {
  v1::TransitionBatch b = OneGoodTransition();
  b.mutable_transitions(0)->set_executed(3);
  EXPECT_TRUE(absl::IsInvalidArgument(ValidateBatch(b, kShape, 3)));
}

TEST(TransitionValidatorTest, RefusesNonFiniteValues) {
  v1::TransitionBatch b = OneGoodTransition();
  b.mutable_transitions(0)->set_chunk(5, std::nanf(""));
  EXPECT_TRUE(absl::IsInvalidArgument(ValidateBatch(b, kShape, 3)));
  b = OneGoodTransition();
  b.mutable_transitions(0)->set_reward_disc(INFINITY);
  EXPECT_TRUE(absl::IsInvalidArgument(ValidateBatch(b, kShape, 3)));
  b = OneGoodTransition();
  b.mutable_transitions(0)->set_logp_old(0.5);  // a probability above 1
  EXPECT_TRUE(absl::IsInvalidArgument(ValidateBatch(b, kShape, 3)));
}

TEST(TransitionValidatorTest, RefusesVersionsFromTheFutureButNotOldOnes) {
  v1::TransitionBatch b = OneGoodTransition();
  EXPECT_TRUE(absl::IsInvalidArgument(ValidateBatch(b, kShape, 2)));
  EXPECT_TRUE(ValidateBatch(b, kShape, 9).ok());  // stale: counted later, not invalid
}

TEST(TransitionValidatorTest, RefusesEnvIdsOutOfRange) {
  v1::TransitionBatch b = OneGoodTransition();
  b.mutable_transitions(0)->set_env_id(2);
  EXPECT_TRUE(absl::IsInvalidArgument(ValidateBatch(b, kShape, 3)));
}

TransitionShape BoundedShape() {
  TransitionShape shape = kShape;
  shape.num_stages = 3;
  shape.max_steps = 100;
  shape.reward_min = 0.0;
  shape.reward_max = 1.0;
  v1::NormStats norm;
  for (int i = 0; i < 3; ++i) norm.add_obs_min(-1.0f), norm.add_obs_max(1.0f);
  SetValueBounds(norm, 10.0, &shape);  // [-121, 121]
  return shape;
}

TEST(TransitionValidatorTest, RefusesFiniteButAbsurdValues) {
  const TransitionShape shape = BoundedShape();
  EXPECT_TRUE(ValidateBatch(OneGoodTransition(), shape, 3).ok());
  struct Case {
    std::function<void(v1::ChunkTransitionProto*)> poison;
    std::string what;
  };
  const std::vector<Case> cases = {
      {[](auto* t) { t->set_obs(1, 1e30f); }, "obs[1] = 1e+30"},
      {[](auto* t) { t->set_next_obs(2, -122.0f); }, "next_obs[2]"},
      {[](auto* t) { t->set_chunk(5, 3e38f); }, "chunk[5]"},
      {[](auto* t) { t->set_reward_disc(2.5); }, "reward_disc = 2.5"},
      {[](auto* t) { t->set_reward_disc(-0.1); }, "reward_disc"},
      {[](auto* t) { t->set_stages_done(4); }, "stages_done = 4"},
      {[](auto* t) { t->set_t_start(99); }, "past the episode limit"},
      {[](auto* t) { t->set_t_start(-3); }, "must be >= 0"},
  };
  for (const Case& c : cases) {
    v1::TransitionBatch b = OneGoodTransition();
    c.poison(b.mutable_transitions(0));
    const absl::Status s = ValidateBatch(b, shape, 3);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.what;
    EXPECT_NE(std::string(s.message()).find(c.what), std::string::npos) << s;
  }
  // Two steps of reward 1 are fine; a value inside the widened range too.
  v1::TransitionBatch ok = OneGoodTransition();
  ok.mutable_transitions(0)->set_reward_disc(2.0);
  ok.mutable_transitions(0)->set_obs(0, 120.0f);
  EXPECT_TRUE(ValidateBatch(ok, shape, 3).ok());
  // A dimension the demos barely moved (a hand quaternion component at -0.99
  // throughout) still takes a rollout's sign-flipped +0.9: seen in a real run.
  TransitionShape narrow = kShape;
  v1::NormStats norm;
  for (int i = 0; i < 3; ++i) norm.add_obs_min(-1.0f), norm.add_obs_max(-0.98f);
  SetValueBounds(norm, 10.0, &narrow);
  v1::TransitionBatch flipped = OneGoodTransition();
  flipped.mutable_transitions(0)->set_obs(0, 0.9f);
  flipped.mutable_transitions(0)->set_next_obs(0, 0.9f);
  EXPECT_TRUE(ValidateBatch(flipped, narrow, 3).ok());
}

TEST(TransitionValidatorTest, RefusesInconsistentEpisodeSummaries) {
  const TransitionShape shape = BoundedShape();
  const std::vector<std::pair<std::function<void(v1::IterationSummary*)>, std::string>> cases = {
      {[](auto* s) { s->set_episodes(-1); }, "episodes = -1"},
      {[](auto* s) { s->set_episodes(int64_t{1} << 50); }, "absurd"},
      {[](auto* s) { s->set_episodes(2), s->set_successes(3); }, "successes = 3"},
      {[](auto* s) { s->set_episodes(2), s->set_stage_fraction_sum(2.5); }, "stage_fraction_sum"},
      {[](auto* s) { s->set_episodes(2), s->add_stage_episodes(5); }, "stage count of 5"},
      {[](auto* s) {
         s->set_episodes(2);
         for (int k = 0; k < 4; ++k) s->add_stage_episodes(1);
       },
       "4 stage counts for 3 stages"},
  };
  for (const auto& [poison, what] : cases) {
    v1::TransitionBatch b = OneGoodTransition();
    poison(b.mutable_summary());
    const absl::Status s = ValidateBatch(b, shape, 3);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << what;
    EXPECT_NE(std::string(s.message()).find(what), std::string::npos) << s;
  }
  v1::TransitionBatch good = OneGoodTransition();
  good.mutable_summary()->set_episodes(4);
  good.mutable_summary()->set_successes(1);
  good.mutable_summary()->set_stage_fraction_sum(2.0);
  good.mutable_summary()->add_stage_episodes(3);
  EXPECT_TRUE(ValidateBatch(good, shape, 3).ok());
}

TEST(TransitionValidatorTest, FromProtoKeepsEveryField) {
  v1::ChunkTransitionProto p = OneGoodTransition().transitions(0);
  p.set_reward_disc(0.75);
  p.set_truncated(true);
  p.set_stages_done(1);
  const ChunkTransition c = DecodeTransition(p);
  EXPECT_EQ(c.env, 1);
  EXPECT_EQ(c.h, 2);
  EXPECT_EQ(c.executed, 2);
  EXPECT_DOUBLE_EQ(c.logp, -1.2);
  EXPECT_DOUBLE_EQ(c.reward, 0.75);
  EXPECT_TRUE(c.truncated);
  EXPECT_FALSE(c.terminated);
  EXPECT_EQ(c.obs.size(), 3u);
  EXPECT_EQ(c.chunk_n.size(), 8u);
  EXPECT_FLOAT_EQ(c.next_obs[2], 0.25f);
}

}  // namespace
}  // namespace dehp::service
