#include "common/chunk_shape.h"

#include <string>

#include "gtest/gtest.h"

namespace dehp {
namespace {

TEST(ChunkShapeTest, ValidationNamesWhatAndTheFieldOutOfRange) {
  EXPECT_TRUE(ValidateChunkShape({49, 7, 16}, "policy").ok());
  EXPECT_TRUE(ValidateChunkShape({kMaxObsDim, kMaxActionDim, kMaxHorizon}, "policy").ok());
  const struct {
    ChunkShape shape;
    const char* field;
  } bad[] = {{{0, 7, 16}, "obs_dim"},      {{kMaxObsDim + 1, 7, 16}, "obs_dim"},
             {{49, -1, 16}, "action_dim"}, {{49, kMaxActionDim + 1, 16}, "action_dim"},
             {{49, 7, 0}, "horizon"},      {{49, 7, kMaxHorizon + 1}, "horizon"}};
  for (const auto& b : bad) {
    const absl::Status s = ValidateChunkShape(b.shape, "file 'x.ckpt'");
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << b.shape.ToString();
    EXPECT_NE(s.message().find(b.field), absl::string_view::npos) << s;
    EXPECT_NE(s.message().find("file 'x.ckpt'"), absl::string_view::npos) << s;
  }
}

TEST(ChunkShapeTest, MismatchNamesBothSidesAndTheirShapes) {
  EXPECT_TRUE(CheckSameChunkShape({49, 7, 16}, "a", {49, 7, 16}, "b").ok());
  const absl::Status s = CheckSameChunkShape({49, 7, 16}, "the head", {44, 7, 8}, "the task");
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(),
            "the head has obs 49, action 7, H 16 but the task has obs 44, action 7, H 8");
  EXPECT_EQ((ChunkShape{2, 3, 4}).chunk_size(), 12);
}

TEST(ChunkShapeTest, ProtoRoundTrip) {
  const ChunkShape s{49, 7, 16};
  EXPECT_EQ(FromProto(ToProto(s)), s);
  v1::LearnerCheckpoint c;
  *c.mutable_shape() = ToProto(s);
  EXPECT_EQ(ChunkShapeOf(c), s);
}

// Messages written before ChunkShape carry the three legacy fields.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
template <class Message>
void CheckLegacy() {
  Message m;
  m.set_obs_dim(5);
  m.set_action_dim(3);
  m.set_horizon(4);
  EXPECT_EQ(ChunkShapeOf(m), (ChunkShape{5, 3, 4}));
  // Resolved: the shape moves into `shape`, and the legacy fields are gone.
  ResolveChunkShape(&m);
  EXPECT_TRUE(m.has_shape());
  EXPECT_EQ(FromProto(m.shape()), (ChunkShape{5, 3, 4}));
  EXPECT_EQ(m.obs_dim(), 0);
  EXPECT_EQ(m.action_dim(), 0);
  EXPECT_EQ(m.horizon(), 0);
  // Where both are present, `shape` wins and is kept.
  Message both;
  *both.mutable_shape() = ToProto(ChunkShape{9, 2, 8});
  both.set_obs_dim(5);
  EXPECT_EQ(ChunkShapeOf(both), (ChunkShape{9, 2, 8}));
  ResolveChunkShape(&both);
  EXPECT_EQ(FromProto(both.shape()), (ChunkShape{9, 2, 8}));
  EXPECT_EQ(both.obs_dim(), 0);
}
#pragma GCC diagnostic pop

TEST(ChunkShapeTest, LegacyFieldsAreReadWhereShapeIsAbsent) {
  CheckLegacy<v1::DiffusionMlpConfig>();
  CheckLegacy<v1::RegisterRequest>();
  CheckLegacy<v1::LearnerCheckpoint>();
  // An empty message has the empty shape, which validation refuses.
  EXPECT_FALSE(ValidateChunkShape(ChunkShapeOf(v1::RegisterRequest()), "request").ok());
}

}  // namespace
}  // namespace dehp
