#include "learner/service/checkpoint_dir.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "gtest/gtest.h"

namespace dehp::service {
namespace {

namespace fs = std::filesystem;

v1::LearnerCheckpoint Checkpoint(int iteration, float value) {
  v1::LearnerCheckpoint c;
  c.set_iteration(iteration);
  for (auto* list : {c.mutable_head(), c.mutable_critic_adam_v()}) {
    v1::Tensor* t = list->Add();
    t->set_name(list == c.mutable_head() ? "head.0.weight" : "critic.1.bias");
    t->add_shape(2);
    t->add_data(0.5f);
    t->add_data(value);
  }
  return c;
}

TEST(CheckpointDirTest, NeverWritesNonFiniteWeightsOrMoments) {
  const std::string dir = testing::TempDir() + "/ckpt_dir_nonfinite";
  fs::remove_all(dir);
  fs::create_directories(dir);
  CheckpointDir d(dir, 3);
  ASSERT_TRUE(d.Write(Checkpoint(5, 1.0f)).ok());
  for (float bad : {std::nanf(""), HUGE_VALF}) {
    const absl::Status s = d.Write(Checkpoint(10, bad));
    EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss);
    EXPECT_NE(std::string(s.message()).find("holds NaN or Inf"), std::string::npos) << s;
  }
  EXPECT_FALSE(fs::exists(dir + "/ckpt-000010.ckpt"));
  std::string path;
  absl::StatusOr<v1::LearnerCheckpoint> newest = d.Newest(&path);
  ASSERT_TRUE(newest.ok()) << newest.status();
  EXPECT_EQ(newest->iteration(), 5);
}

TEST(CheckpointDirTest, RotationCountsReadableCheckpointsOnly) {
  const std::string dir = testing::TempDir() + "/ckpt_dir_rotation";
  fs::remove_all(dir);
  fs::create_directories(dir);
  CheckpointDir d(dir, 2);
  std::string path;
  EXPECT_TRUE(absl::IsNotFound(d.Newest(&path).status()));
  // Files with checkpoint names that are not checkpoints, numbered above the run.
  for (const char* junk : {"/ckpt-000090.ckpt", "/ckpt-000091.ckpt"}) {
    std::FILE* f = std::fopen((dir + junk).c_str(), "w");
    std::fputs("not a checkpoint", f);
    std::fclose(f);
  }
  EXPECT_TRUE(absl::IsDataLoss(d.Newest(&path).status()));  // files, none readable
  for (int it : {1, 2, 3}) ASSERT_TRUE(d.Write(Checkpoint(it, 1.0f)).ok());
  // The two newest valid ones stay; the junk neither counts nor is deleted.
  EXPECT_FALSE(fs::exists(dir + "/ckpt-000001.ckpt"));
  EXPECT_TRUE(fs::exists(dir + "/ckpt-000002.ckpt"));
  EXPECT_TRUE(fs::exists(dir + "/ckpt-000003.ckpt"));
  EXPECT_TRUE(fs::exists(dir + "/ckpt-000090.ckpt"));
  EXPECT_EQ(d.Files().size(), 4u);
  absl::StatusOr<v1::LearnerCheckpoint> newest = d.Newest(&path);
  ASSERT_TRUE(newest.ok()) << newest.status();
  EXPECT_EQ(newest->iteration(), 3);
}

}  // namespace
}  // namespace dehp::service
