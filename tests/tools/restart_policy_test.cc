#include "tools/dehp/restart_policy.h"

#include "gtest/gtest.h"

namespace dehp::cli {
namespace {

const absl::Time kT0 = absl::FromUnixSeconds(1'000'000);

RestartPolicy Policy() {
  return RestartPolicy(/*max_restarts=*/3, /*window=*/absl::Seconds(600), absl::Seconds(1),
                       absl::Seconds(30));
}

TEST(RestartPolicyTest, GivesUpOnlyWhenTooManyCrashesFallInsideTheWindow) {
  RestartPolicy p = Policy();
  EXPECT_FALSE(p.OnCrash(kT0).give_up);
  EXPECT_FALSE(p.OnCrash(kT0 + absl::Seconds(10)).give_up);
  EXPECT_FALSE(p.OnCrash(kT0 + absl::Seconds(20)).give_up);
  const RestartPolicy::Decision d = p.OnCrash(kT0 + absl::Seconds(30));
  EXPECT_TRUE(d.give_up);
  EXPECT_EQ(d.recent, 4);
}

TEST(RestartPolicyTest, CrashesSpreadOverALongRunAreSurvived) {
  RestartPolicy p = Policy();
  // One crash every 11 minutes for a day: never more than one in a window.
  for (int k = 0; k < 130; ++k) {
    const RestartPolicy::Decision d = p.OnCrash(kT0 + absl::Minutes(11) * k);
    ASSERT_FALSE(d.give_up) << "crash " << k;
    EXPECT_EQ(d.recent, 1);
    EXPECT_EQ(d.delay, absl::Seconds(1));
  }
  EXPECT_EQ(p.total(), 130);
}

TEST(RestartPolicyTest, BackoffDoublesWithRecentCrashesUpToTheCap) {
  RestartPolicy p(/*max_restarts=*/100, absl::Seconds(600), absl::Seconds(1), absl::Seconds(30));
  const absl::Duration want[] = {absl::Seconds(1), absl::Seconds(2),  absl::Seconds(4),
                                 absl::Seconds(8), absl::Seconds(16), absl::Seconds(30),
                                 absl::Seconds(30)};
  for (int k = 0; k < 7; ++k) EXPECT_EQ(p.OnCrash(kT0 + absl::Seconds(k)).delay, want[k]) << k;
  // Once the window has passed, the backoff starts over.
  EXPECT_EQ(p.OnCrash(kT0 + absl::Seconds(700)).delay, absl::Seconds(1));
}

}  // namespace
}  // namespace dehp::cli
