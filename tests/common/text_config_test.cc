#include "common/text_config.h"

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
        "configs/leg_assembly_policy.textproto", "configs/bimanual_insertion_policy.textproto"}) {
    v1::PolicySpec spec;
    const absl::Status s = LoadTextConfig(std::string(DEHP_SOURCE_DIR "/") + path, &spec);
    EXPECT_TRUE(s.ok()) << s;
    EXPECT_GT(spec.model().shape().obs_dim(), 0) << path;
  }
}

TEST(TextConfigTest, ParsesShippedTaskAndTrainConfigs) {
  for (const char* path :
       {"configs/leg_assembly_low.textproto", "configs/leg_assembly_med.textproto",
        "configs/multi_insertion_rack_dt4.textproto", "configs/point_insert_post.textproto",
        "configs/bimanual_insertion_tilted.textproto"}) {
    v1::TaskConfig task;
    const absl::Status s = LoadTextConfig(std::string(DEHP_SOURCE_DIR "/") + path, &task);
    EXPECT_TRUE(s.ok()) << s;
    EXPECT_FALSE(task.name().empty()) << path;
  }
  for (const char* path :
       {"configs/leg_assembly_train.textproto", "configs/multi_insertion_train.textproto",
        "configs/bimanual_insertion_train.textproto"}) {
    v1::TrainConfig train;
    const absl::Status s = LoadTextConfig(std::string(DEHP_SOURCE_DIR "/") + path, &train);
    EXPECT_TRUE(s.ok()) << s;
    EXPECT_GT(train.ppo().gamma(), 0.9) << path;
  }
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
