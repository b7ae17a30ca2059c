#include "common/text_config.h"

#include "common/chunk_shape.h"
#include "dehp/v1/dehp.pb.h"
#include "dehp/v1/policy.pb.h"
#include "dehp/v1/task.pb.h"
#include "gtest/gtest.h"

namespace dehp {
namespace {

TEST(TextConfigTest, ParsesShippedConfigs) {
  for (const char* path :
       {"configs/policy_1024x3.textproto", "configs/policy_512x3.textproto",
        "configs/policy_ln7.textproto", "configs/demo_reach.textproto",
        "configs/leg_assembly_policy.textproto", "configs/bimanual_insertion_policy.textproto",
        "configs/point_insert_policy.textproto"}) {
    v1::PolicySpec spec;
    const absl::Status s = LoadTextConfig(std::string(DEHP_SOURCE_DIR "/") + path, &spec);
    EXPECT_TRUE(s.ok()) << s;
    EXPECT_FALSE(spec.model().mlp_dims().empty()) << path;
  }
}

TEST(TextConfigTest, ParsesShippedTaskAndTrainConfigs) {
  for (const char* path :
       {"configs/leg_assembly_low.textproto", "configs/leg_assembly_med.textproto",
        "configs/multi_insertion_rack_dt4.textproto", "configs/point_insert_post.textproto",
        "configs/bimanual_insertion_tilted.textproto",
        "configs/point_insert_quickstart.textproto"}) {
    v1::TaskConfig task;
    const absl::Status s = LoadTextConfig(std::string(DEHP_SOURCE_DIR "/") + path, &task);
    EXPECT_TRUE(s.ok()) << s;
    EXPECT_FALSE(task.name().empty()) << path;
  }
  for (const char* path :
       {"configs/leg_assembly_train.textproto", "configs/multi_insertion_train.textproto",
        "configs/bimanual_insertion_train.textproto", "configs/point_insert_train.textproto"}) {
    v1::TrainConfig train;
    const absl::Status s = LoadTextConfig(std::string(DEHP_SOURCE_DIR "/") + path, &train);
    EXPECT_TRUE(s.ok()) << s;
    EXPECT_GT(train.ppo().gamma(), 0.9) << path;
  }
}

// tools/quickstart.sh pretrains configs/point_insert_policy.textproto on this
// task: the policy config leaves the chunk shape to the task (dehp pretrain
// fills it), so the policy's H is the task's 16 and the H = 8 tasks share the
// config. The task must keep what gives it a horizon trade-off (the post and
// the memoryless precision law; results/README.md, quickstart).
TEST(TextConfigTest, QuickstartTaskAndPolicyAgree) {
  v1::TaskConfig task;
  ASSERT_TRUE(
      LoadTextConfig(DEHP_SOURCE_DIR "/configs/point_insert_quickstart.textproto", &task).ok());
  v1::PolicySpec spec;
  ASSERT_TRUE(LoadTextConfig(DEHP_SOURCE_DIR "/configs/point_insert_policy.textproto", &spec).ok());
  EXPECT_EQ(task.name(), "point_insert");
  EXPECT_EQ(task.point_insert().horizon(), 16);
  EXPECT_FALSE(spec.model().has_shape());
  EXPECT_EQ(ChunkShapeOf(spec.model()), ChunkShape{});  // nor the fields before it
  EXPECT_TRUE(task.point_insert().obstacle());
  EXPECT_TRUE(task.point_insert().feedback_descent());
}

TEST(TextConfigTest, UnknownFieldIsAnErrorWithPosition) {
  v1::PolicySpec spec;
  const absl::Status s = ParseTextConfig("model {\n  obs_dim: 3\n  hidden: 4\n}\n", "cfg", &spec);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("line 3"), absl::string_view::npos) << s;
  EXPECT_NE(s.message().find("hidden"), absl::string_view::npos) << s;
}

TEST(TextConfigTest, MissingFileIsNotFound) {
  v1::PolicySpec spec;
  EXPECT_EQ(LoadTextConfig("/nonexistent/x.textproto", &spec).code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace dehp
