// head.ckpt / head_best.ckpt: a head-only checkpoint round-trips to the same
// logits; a checkpoint of other shapes is refused with a message naming the
// file; a corrupt file is refused.
#include "common/dehp/head_checkpoint.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/nn/tensor_codec.h"
#include "gtest/gtest.h"

namespace dehp {
namespace {

TEST(HeadCheckpointTest, HeadOnlyRoundTripGivesTheSameLogits) {
  v1::HeadConfig config;
  config.add_hidden_dims(8);
  auto head = ExecutionHorizonHead<float>::Create(3, 4 * 2, 4, config);
  ASSERT_TRUE(head.ok());
  Rng rng(5);
  (*head)->Initialize(&rng);
  for (nn::Parameter<float>* p : (*head)->parameters()) p->value.setRandom();
  google::protobuf::RepeatedPtrField<v1::Tensor> tensors;
  nn::ExportTensors((*head)->parameters(), &tensors);
  const std::string path = testing::TempDir() + "/head_best_roundtrip.ckpt";
  ASSERT_TRUE(WriteHeadCheckpoint(
                  path, HeadOnlyCheckpoint(ChunkShape{3, 2, 4}, config, tensors, 40, 0xabcd, "t"))
                  .ok());
  v1::LearnerCheckpoint read;
  auto back = ReadHeadCheckpoint(path, ChunkShape{3, 2, 4}, "t", &read);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(read.version(), 40);
  EXPECT_EQ(read.base_policy_crc32c(), 0xabcdu);
  EXPECT_EQ(read.critic_size(), 0);
  nn::MatrixF in = nn::MatrixF::Random(5, 11), a, b;
  (*head)->Forward(in, &a, nullptr);
  (*back)->Forward(in, &b, nullptr);
  EXPECT_EQ(a, b);

  auto wrong = ReadHeadCheckpoint(path, ChunkShape{3, 2, 8}, "other", nullptr);
  EXPECT_TRUE(absl::IsFailedPrecondition(wrong.status()));
  EXPECT_NE(wrong.status().message().find(path), absl::string_view::npos);

  {  // one flipped byte in the payload
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-3, std::ios::end);
    f.put('\x7f');
  }
  EXPECT_FALSE(ReadHeadCheckpoint(path, ChunkShape{3, 2, 4}, "t", nullptr).ok());
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace dehp
