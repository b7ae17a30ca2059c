// The head checkpoint (head.ckpt, head_best.ckpt): a dehp.v1.LearnerCheckpoint
// that `dehp eval --head` reads. Written and read here only: the learner's
// checkpoint directory writes head.ckpt with its full state, the live
// evaluation head_best.ckpt with the head alone, and both are read back by
// ReadHeadCheckpoint.
#ifndef DEHP_COMMON_DEHP_HEAD_CHECKPOINT_H_
#define DEHP_COMMON_DEHP_HEAD_CHECKPOINT_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/chunk_shape.h"
#include "common/dehp/execution_horizon_head.h"
#include "dehp/v1/dehp.pb.h"

namespace dehp {

// Writes `checkpoint` (full learner state, or the head only) atomically.
absl::Status WriteHeadCheckpoint(const std::string& path, const v1::LearnerCheckpoint& checkpoint);

// A head-only checkpoint of `head`'s tensors (no critic, no optimiser state).
v1::LearnerCheckpoint HeadOnlyCheckpoint(const ChunkShape& shape, const v1::HeadConfig& config,
                                         const google::protobuf::RepeatedPtrField<v1::Tensor>& head,
                                         int64_t version, uint32_t base_policy_crc32c,
                                         const std::string& task);

// Reads a head checkpoint and builds its head. FAILED_PRECONDITION, naming
// the file, if its shape is not `shape` (the task's); the
// checkpoint's error if it is unreadable. *checkpoint (if not null) gets the
// message as read.
absl::StatusOr<std::unique_ptr<ExecutionHorizonHead<float>>> ReadHeadCheckpoint(
    const std::string& path, const ChunkShape& shape, const std::string& task,
    v1::LearnerCheckpoint* checkpoint);

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_HEAD_CHECKPOINT_H_
