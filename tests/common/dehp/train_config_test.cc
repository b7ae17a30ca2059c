#include "common/dehp/train_config.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <string>

namespace dehp {
namespace {

std::string WriteConfig(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + std::to_string(getpid()) + "_" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(TrainConfigTest, ModeDefaultsToSyncWithoutLag) {
  absl::StatusOr<v1::TrainConfig> c = LoadTrainConfig("");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->mode(), v1::TrainConfig::SYNC);
  EXPECT_FALSE(IsAsync(*c));
  EXPECT_EQ(c->max_policy_lag(), 0);
  EXPECT_EQ(c->chunks_per_iteration(), 0);
  EXPECT_STREQ(ModeName(c->mode()), "sync");
}

TEST(TrainConfigTest, AsyncFromTheFileKeepsItsLagOrDefaultsToTwo) {
  absl::StatusOr<v1::TrainConfig> c =
      LoadTrainConfig(WriteConfig("async.textproto", "mode: ASYNC"));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_TRUE(IsAsync(*c));
  EXPECT_EQ(c->max_policy_lag(), 2);
  c = LoadTrainConfig(WriteConfig("async5.textproto",
                                  "mode: ASYNC max_policy_lag: 5 "
                                  "chunks_per_iteration: 4096"));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->max_policy_lag(), 5);
  EXPECT_EQ(c->chunks_per_iteration(), 4096);
  // A lag means nothing in sync mode: it resolves to 0.
  c = LoadTrainConfig(WriteConfig("sync3.textproto", "mode: SYNC max_policy_lag: 3"));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->max_policy_lag(), 0);
}

TEST(TrainConfigTest, CommandLineOverridesTheFile) {
  const std::string file = WriteConfig("sync.textproto", "mode: SYNC envs: 8");
  TrainConfigOverrides o;
  o.mode = "async";
  absl::StatusOr<v1::TrainConfig> c = LoadTrainConfig(file, o);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_TRUE(IsAsync(*c));
  EXPECT_EQ(c->max_policy_lag(), 2);
  EXPECT_EQ(c->envs(), 8);  // the rest of the file stands
  o.max_policy_lag = 1;
  o.chunks_per_iteration = 100;
  c = LoadTrainConfig(file, o);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->max_policy_lag(), 1);
  EXPECT_EQ(c->chunks_per_iteration(), 100);
}

TEST(TrainConfigTest, BadValuesNameWhereTheyCameFrom) {
  absl::StatusOr<v1::TrainConfig> c =
      LoadTrainConfig(WriteConfig("badlag.textproto", "mode: ASYNC max_policy_lag: 5000"));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("badlag.textproto"), std::string::npos) << c.status();
  EXPECT_NE(c.status().message().find("max_policy_lag"), std::string::npos) << c.status();
  TrainConfigOverrides o;
  o.mode = "fast";
  c = LoadTrainConfig("", o);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("--mode=fast: use sync or async"), std::string::npos)
      << c.status();
  o.mode = "async";
  o.chunks_per_iteration = 2000000000;
  c = LoadTrainConfig("", o);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("the command line: chunks_per_iteration"), std::string::npos)
      << c.status();
}

}  // namespace
}  // namespace dehp
