// Policy checkpoints round-trip exactly; every kind of bad file is refused
// with a status that names the file, and never yields a partial policy.
#include "common/diffusion/policy_checkpoint.h"

#include <dirent.h>
#include <unistd.h>

#include <cstdio>

#include "common/checkpoint.h"
#include "common/file_io.h"
#include "common/nn/half.h"
#include "common/nn/tensor_codec.h"
#include "gtest/gtest.h"
#include "tests/common/diffusion/test_policy.h"

namespace dehp::diffusion {
namespace {

class PolicyCheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/dehp_ckpt_XXXXXX";
    dir_ = ::mkdtemp(tmpl);
    path_ = dir_ + "/policy.ckpt";
    policy_ = MakeTestPolicy(21);
    ASSERT_TRUE(SavePolicy(path_, MakePolicyCheckpoint(*policy_, 42, "unit")).ok());
    bytes_ = *ReadFile(path_);
  }
  void TearDown() override { std::system(("rm -rf " + dir_).c_str()); }

  // Writes bytes to a sibling file and tries to load it.
  absl::Status LoadBytes(const std::string& bytes) {
    const std::string p = dir_ + "/bad.ckpt";
    EXPECT_TRUE(WriteFileAtomic(p, bytes).ok());
    absl::StatusOr<std::unique_ptr<DiffusionPolicy>> loaded = LoadPolicy(p);
    if (!loaded.ok()) {
      EXPECT_NE(loaded.status().message().find("bad.ckpt"), absl::string_view::npos)
          << "message should name the file: " << loaded.status();
    }
    return loaded.status();
  }

  absl::Status LoadModified(const std::function<void(v1::PolicyCheckpoint*)>& edit) {
    v1::PolicyCheckpoint ckpt = MakePolicyCheckpoint(*policy_, 42, "unit");
    edit(&ckpt);
    const std::string p = dir_ + "/bad.ckpt";
    EXPECT_TRUE(WriteCheckpoint(p, ckpt).ok());
    return LoadPolicy(p).status();
  }

  std::string dir_, path_, bytes_;
  std::unique_ptr<DiffusionPolicy> policy_;
};

TEST_F(PolicyCheckpointTest, RoundTripsWeightsStatsAndConfigExactly) {
  v1::PolicyCheckpoint raw;
  absl::StatusOr<std::unique_ptr<DiffusionPolicy>> loaded = LoadPolicy(path_, &raw);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(raw.train_step(), 42);
  EXPECT_EQ(raw.task(), "unit");
  const auto& a = policy_->model().parameters();
  const auto& b = (*loaded)->model().parameters();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i]->value, b[i]->value) << a[i]->name;
  EXPECT_EQ((*loaded)->action_normalizer().max(), policy_->action_normalizer().max());
  EXPECT_EQ((*loaded)->sampler_config().ddim_steps(), 5);
}

TEST_F(PolicyCheckpointTest, SaveLeavesNoTemporaryFiles) {
  DIR* d = ::opendir(dir_.c_str());
  int entries = 0;
  while (dirent* e = ::readdir(d)) entries += e->d_name[0] != '.';
  ::closedir(d);
  EXPECT_EQ(entries, 1);
}

TEST_F(PolicyCheckpointTest, RejectsEveryTruncation) {
  for (size_t len : {size_t{0}, size_t{1}, size_t{10}, bytes_.size() / 3, bytes_.size() / 2,
                     bytes_.size() - 100, bytes_.size() - 1}) {
    const absl::Status s = LoadBytes(bytes_.substr(0, len));
    EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << "length " << len << ": " << s;
  }
}

TEST_F(PolicyCheckpointTest, RejectsFlippedPayloadByte) {
  for (size_t pos : {bytes_.size() / 2, bytes_.size() - 20}) {
    std::string bad = bytes_;
    bad[pos] ^= 0x5A;
    const absl::Status s = LoadBytes(bad);
    EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << s;
  }
}

TEST_F(PolicyCheckpointTest, RejectsNonCheckpointFiles) {
  EXPECT_EQ(LoadBytes("hello, this is not a checkpoint").code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(LoadPolicy(dir_ + "/missing.ckpt").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(PolicyCheckpointTest, RejectsOtherFormatVersion) {
  v1::CheckpointFile file;
  ASSERT_TRUE(file.ParseFromString(bytes_));
  file.set_format_version(99);
  const absl::Status s = LoadBytes(file.SerializeAsString());
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("version 99"), absl::string_view::npos) << s;
}

TEST_F(PolicyCheckpointTest, RejectsWrongPayloadType) {
  v1::TrainingState other;
  const std::string p = dir_ + "/other.ckpt";
  ASSERT_TRUE(WriteCheckpoint(p, other).ok());
  EXPECT_EQ(LoadPolicy(p).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(PolicyCheckpointTest, RejectsWrongShapeMissingExtraAndNonFiniteTensors) {
  absl::Status s = LoadModified([](v1::PolicyCheckpoint* c) {
    c->mutable_weights(0)->set_shape(0, c->weights(0).shape(0) + 1);
  });
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("shape"), absl::string_view::npos) << s;
  s = LoadModified([](v1::PolicyCheckpoint* c) { c->mutable_weights()->RemoveLast(); });
  EXPECT_NE(s.message().find("missing tensor"), absl::string_view::npos) << s;
  s = LoadModified([](v1::PolicyCheckpoint* c) { c->add_weights()->set_name("network.extra"); });
  EXPECT_NE(s.message().find("network.extra"), absl::string_view::npos) << s;
  s = LoadModified([](v1::PolicyCheckpoint* c) { c->mutable_weights(2)->set_data(0, NAN); });
  EXPECT_NE(s.message().find("NaN"), absl::string_view::npos) << s;
  s = LoadModified(
      [](v1::PolicyCheckpoint* c) { c->mutable_model()->mutable_shape()->set_horizon(5); });
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  s = LoadModified(
      [](v1::PolicyCheckpoint* c) { c->mutable_norm()->mutable_obs_min()->RemoveLast(); });
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
}

TEST_F(PolicyCheckpointTest, HalfPrecisionWeightsLoadAsTheirRoundedValues) {
  v1::PolicyCheckpoint ckpt = MakePolicyCheckpoint(*policy_, 0, "unit");
  const v1::PolicyCheckpoint full = ckpt;
  ASSERT_TRUE(nn::ConvertTensorsToHalf(ckpt.mutable_weights()).ok());
  // Converting again keeps the half-precision values.
  const std::string once = ckpt.SerializeAsString();
  ASSERT_TRUE(nn::ConvertTensorsToHalf(ckpt.mutable_weights()).ok());
  EXPECT_EQ(ckpt.SerializeAsString(), once);
  ASSERT_GT(ckpt.weights_size(), 0);
  for (const v1::Tensor& t : ckpt.weights()) {
    EXPECT_EQ(t.data_size(), 0) << t.name();
    EXPECT_FALSE(t.data_f16().empty()) << t.name();
  }
  const std::string p = dir_ + "/half.ckpt";
  ASSERT_TRUE(SavePolicy(p, ckpt).ok());
  absl::StatusOr<std::unique_ptr<DiffusionPolicy>> loaded = LoadPolicy(p);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  // Every weight is the float32 one rounded to half, and some differ.
  const auto& got = (*loaded)->model().parameters();
  int64_t changed = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const v1::Tensor& t = full.weights(static_cast<int>(i));
    ASSERT_EQ(t.name(), got[i]->name);
    for (int k = 0; k < t.data_size(); ++k) {
      const float want = nn::HalfToFloat(nn::FloatToHalf(t.data(k)));
      ASSERT_EQ(got[i]->value.data()[k], want) << t.name() << "[" << k << "]";
      changed += want != t.data(k);
    }
  }
  EXPECT_GT(changed, 0);
  // About half the bytes of the weights.
  EXPECT_LT(ckpt.ByteSizeLong(), full.ByteSizeLong() * 0.6);
}

TEST_F(PolicyCheckpointTest, RejectsBadHalfPrecisionTensors) {
  auto half = [](v1::PolicyCheckpoint* c) {
    ASSERT_TRUE(nn::ConvertTensorsToHalf(c->mutable_weights()).ok());
  };
  absl::Status s = LoadModified([&](v1::PolicyCheckpoint* c) {
    half(c);
    c->mutable_weights(1)->add_data(1.0f);  // both encodings
  });
  EXPECT_NE(s.message().find("both"), absl::string_view::npos) << s;
  s = LoadModified([&](v1::PolicyCheckpoint* c) {
    half(c);
    c->mutable_weights(1)->mutable_data_f16()->push_back('\0');  // odd byte count
  });
  EXPECT_NE(s.message().find("multiple of 2"), absl::string_view::npos) << s;
  s = LoadModified([&](v1::PolicyCheckpoint* c) {
    half(c);
    c->mutable_weights(1)->mutable_data_f16()->resize(c->weights(1).data_f16().size() - 2);
  });
  EXPECT_NE(s.message().find("values for shape"), absl::string_view::npos) << s;
  s = LoadModified([&](v1::PolicyCheckpoint* c) {
    half(c);
    std::string* b = c->mutable_weights(2)->mutable_data_f16();
    (*b)[0] = 0x00;
    (*b)[1] = 0x7c;  // +inf
  });
  EXPECT_NE(s.message().find("NaN or Inf"), absl::string_view::npos) << s;
  // A weight beyond half's range is refused at conversion, nothing changed.
  v1::PolicyCheckpoint big = MakePolicyCheckpoint(*policy_, 0, "");
  big.mutable_weights(3)->set_data(0, 70000.0f);
  const std::string before = big.SerializeAsString();
  const absl::Status c = nn::ConvertTensorsToHalf(big.mutable_weights());
  EXPECT_EQ(c.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(c.message().find("70000"), absl::string_view::npos) << c;
  EXPECT_EQ(big.SerializeAsString(), before);
}

TEST_F(PolicyCheckpointTest, FailedImportLeavesParametersUntouched) {
  v1::PolicyCheckpoint ckpt = MakePolicyCheckpoint(*policy_, 0, "");
  std::unique_ptr<DiffusionPolicy> target = MakeTestPolicy(99);
  const nn::MatrixF before = target->model().parameters()[0]->value;
  ckpt.mutable_weights()->RemoveLast();  // valid until the very last tensor
  EXPECT_FALSE(ImportTensors(ckpt.weights(), target->model().parameters(), "x").ok());
  EXPECT_EQ(target->model().parameters()[0]->value, before);
}

}  // namespace
}  // namespace dehp::diffusion
