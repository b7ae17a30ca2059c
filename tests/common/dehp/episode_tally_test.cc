// One tally of episodes: stage counts, merge (also of differently sized stage
// vectors) and the wire form.
#include "common/dehp/episode_tally.h"

#include "gtest/gtest.h"

namespace dehp {
namespace {

TEST(EpisodeTallyTest, CountsStagesAndMergesInAnyOrder) {
  EpisodeTally a(3);
  a.AddEpisode(true, 3, 3);
  a.AddEpisode(false, 1, 3);
  a.env_steps = 100;
  EXPECT_EQ(a.episodes, 2);
  EXPECT_EQ(a.successes, 1);
  EXPECT_DOUBLE_EQ(a.stage_fraction_sum, 4.0 / 3.0);
  EXPECT_EQ(a.stage_episodes, (std::vector<int64_t>{2, 1, 1}));
  EXPECT_DOUBLE_EQ(a.success_rate(), 0.5);

  EpisodeTally b;  // no stages yet: grows on the first episode
  b.AddEpisode(false, 2, 3);
  b.env_steps = 50;
  EpisodeTally ab = a, ba = b;
  ab.Merge(b);
  ba.Merge(a);
  for (const EpisodeTally* t : {&ab, &ba}) {
    EXPECT_EQ(t->episodes, 3);
    EXPECT_EQ(t->successes, 1);
    EXPECT_EQ(t->env_steps, 150);
    EXPECT_EQ(t->stage_episodes, (std::vector<int64_t>{3, 2, 1}));
  }
  EXPECT_DOUBLE_EQ(EpisodeTally().success_rate(), 0.0);
}

TEST(EpisodeTallyTest, RoundTripsThroughItsWireForm) {
  EpisodeTally t(2);
  t.AddEpisode(true, 2, 2);
  t.AddEpisode(false, 5, 2);  // more stages than the task has counts as all of them
  t.env_steps = 77;
  const EpisodeTally back = EpisodeTally::FromProto(t.ToProto());
  EXPECT_EQ(back.episodes, 2);
  EXPECT_EQ(back.successes, 1);
  EXPECT_EQ(back.env_steps, 77);
  EXPECT_EQ(back.stage_episodes, (std::vector<int64_t>{2, 2}));
  EXPECT_DOUBLE_EQ(back.stage_fraction_sum, 2.0);
  EXPECT_DOUBLE_EQ(back.stage_success(), 1.0);
}

}  // namespace
}  // namespace dehp
