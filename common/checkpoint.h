// Checkpoint envelope: every checkpoint file is one dehp.v1.CheckpointFile
// with a magic string, a format version, the payload's message type and a
// CRC-32C of the payload bytes. Writes are atomic (temp file + rename).
#ifndef DEHP_COMMON_CHECKPOINT_H_
#define DEHP_COMMON_CHECKPOINT_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "google/protobuf/message.h"

namespace dehp {

inline constexpr char kCheckpointMagic[] = "dehp-checkpoint";
inline constexpr uint32_t kCheckpointFormatVersion = 1;

absl::Status WriteCheckpoint(const std::string& path, const google::protobuf::Message& payload);

// Reads path into payload. Errors, all naming the file:
//   NOT_FOUND / PERMISSION_DENIED   the file cannot be opened;
//   DATA_LOSS                       truncated, corrupted (bad CRC) or not a checkpoint;
//   FAILED_PRECONDITION             another format version or payload type.
// On error payload is left cleared.
absl::Status ReadCheckpoint(const std::string& path, google::protobuf::Message* payload);

}  // namespace dehp

#endif  // DEHP_COMMON_CHECKPOINT_H_
