#include "common/dehp/transition_codec.h"

#include "gtest/gtest.h"

namespace dehp {
namespace {

TEST(TransitionCodecTest, ARoundTripIsExact) {
  ChunkTransition c;
  c.env = 5;
  c.episode = 1234567890123;
  c.chunk_index = 17;
  c.t_start = 301;
  c.obs = {0.1f, -2.5f, 1e-7f};
  c.chunk_n = {0.25f, -0.75f, 1.0f, -1.0f};
  c.h = 3;
  c.executed = 2;
  c.logp = -1.2345678901234567;  // needs a double on the wire
  c.reward = 0.98765432109876543;
  c.terminated = false;
  c.truncated = true;
  c.stages_done = 2;
  c.next_obs = {0.2f, -2.4f, 2e-7f};
  c.policy_version = 99;
  const ChunkTransition d = DecodeTransition(EncodeTransition(c));
  EXPECT_EQ(d.env, c.env);
  EXPECT_EQ(d.episode, c.episode);
  EXPECT_EQ(d.chunk_index, c.chunk_index);
  EXPECT_EQ(d.t_start, c.t_start);
  EXPECT_EQ(d.obs, c.obs);
  EXPECT_EQ(d.chunk_n, c.chunk_n);
  EXPECT_EQ(d.h, c.h);
  EXPECT_EQ(d.executed, c.executed);
  EXPECT_EQ(d.logp, c.logp);
  EXPECT_EQ(d.reward, c.reward);
  EXPECT_EQ(d.terminated, c.terminated);
  EXPECT_EQ(d.truncated, c.truncated);
  EXPECT_EQ(d.stages_done, c.stages_done);
  EXPECT_EQ(d.next_obs, c.next_obs);
  EXPECT_EQ(d.policy_version, c.policy_version);
  // And the wire form is stable: encoding the decoded value gives the same bytes.
  EXPECT_EQ(EncodeTransition(d).SerializeAsString(), EncodeTransition(c).SerializeAsString());
}

}  // namespace
}  // namespace dehp
