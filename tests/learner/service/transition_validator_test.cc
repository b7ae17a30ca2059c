#include "learner/service/transition_validator.h"

#include <cmath>

#include "gtest/gtest.h"

namespace dehp::service {
namespace {

constexpr TransitionShape kShape = {/*obs_dim=*/3, /*action_dim=*/2, /*horizon=*/4, /*envs=*/2};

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

TEST(TransitionValidatorTest, FromProtoKeepsEveryField) {
  v1::ChunkTransitionProto p = OneGoodTransition().transitions(0);
  p.set_reward_disc(0.75);
  p.set_truncated(true);
  p.set_stages_done(1);
  const ChunkTransition c = FromProto(p);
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
