#include "common/dehp/head_checkpoint.h"

#include "absl/strings/str_cat.h"
#include "common/checkpoint.h"
#include "common/nn/tensor_codec.h"

namespace dehp {

absl::Status WriteHeadCheckpoint(const std::string& path, const v1::LearnerCheckpoint& checkpoint) {
  return WriteCheckpoint(path, checkpoint);
}

v1::LearnerCheckpoint HeadOnlyCheckpoint(const ChunkShape& shape, const v1::HeadConfig& config,
                                         const google::protobuf::RepeatedPtrField<v1::Tensor>& head,
                                         int64_t version, uint32_t base_policy_crc32c,
                                         const std::string& task) {
  v1::LearnerCheckpoint c;
  *c.mutable_shape() = ToProto(shape);
  *c.mutable_head_config() = config;
  *c.mutable_head() = head;
  c.set_iteration(version);
  c.set_version(version);
  c.set_base_policy_crc32c(base_policy_crc32c);
  c.set_task(task);
  return c;
}

absl::StatusOr<std::unique_ptr<ExecutionHorizonHead<float>>> ReadHeadCheckpoint(
    const std::string& path, const ChunkShape& shape, const std::string& task,
    v1::LearnerCheckpoint* checkpoint) {
  v1::LearnerCheckpoint local;
  v1::LearnerCheckpoint& c = checkpoint != nullptr ? *checkpoint : local;
  absl::Status s = ReadCheckpoint(path, &c);
  if (!s.ok()) return s;
  ResolveChunkShape(&c);
  s = CheckSameChunkShape(ChunkShapeOf(c), absl::StrCat("head '", path, "'"), shape,
                          absl::StrCat("task ", task));
  if (!s.ok()) return absl::FailedPreconditionError(s.message());
  auto head = ExecutionHorizonHead<float>::Create(shape, c.head_config());
  if (!head.ok()) return head.status();
  s = nn::ImportTensors(c.head(), (*head)->parameters(), absl::StrCat("head '", path, "'"));
  if (!s.ok()) return s;
  return std::move(*head);
}

}  // namespace dehp
