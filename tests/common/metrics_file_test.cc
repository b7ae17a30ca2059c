#include "common/metrics_file.h"

#include <cmath>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "gtest/gtest.h"

namespace dehp {
namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(MetricsFileTest, RewindsCsvAndJsonLinesToAnIteration) {
  const std::string dir = ::testing::TempDir();
  const std::string csv = dir + "/m.csv", jl = dir + "/m.jsonl";
  std::ofstream(csv) << "iteration,loss\n0,1.5\n1,1.2\n2,1.1\n3,0.9\n";
  std::ofstream(jl) << "{\"iteration\": 0, \"x\": 1}\n{\"iteration\": 1}\n{\"iteration\": 12}\n";
  ASSERT_TRUE(TruncateMetricsFile(csv, 1, true).ok());
  ASSERT_TRUE(TruncateMetricsFile(jl, 1, false).ok());
  EXPECT_EQ(Slurp(csv), "iteration,loss\n0,1.5\n1,1.2\n");
  EXPECT_EQ(Slurp(jl), "{\"iteration\": 0, \"x\": 1}\n{\"iteration\": 1}\n");
  EXPECT_TRUE(TruncateMetricsFile(dir + "/missing.csv", 3, true).ok());
  EXPECT_FALSE(std::filesystem::exists(dir + "/missing.csv"));
}

TEST(MetricsFileTest, NonFiniteNumbersAreJsonNull) {
  EXPECT_EQ(JsonNumber(0.125, 3), "0.125");
  EXPECT_EQ(JsonNumber(-2.0, 1), "-2.0");
  EXPECT_EQ(JsonNumber(std::nan(""), 4), "null");
  EXPECT_EQ(JsonNumber(HUGE_VAL, 4), "null");
  EXPECT_EQ(JsonNumber(-HUGE_VAL, 4), "null");
}

}  // namespace
}  // namespace dehp
