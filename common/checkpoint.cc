#include "common/checkpoint.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/crc32c.h"
#include "common/file_io.h"
#include "dehp/v1/checkpoint.pb.h"

namespace dehp {

absl::Status WriteCheckpoint(const std::string& path, const google::protobuf::Message& payload) {
  v1::CheckpointFile file;
  file.set_magic(kCheckpointMagic);
  file.set_format_version(kCheckpointFormatVersion);
  file.set_payload_type(payload.GetDescriptor()->full_name());
  if (!payload.SerializeToString(file.mutable_payload())) {
    return absl::InternalError(absl::StrCat("checkpoint '", path, "': cannot serialize payload"));
  }
  file.set_payload_crc32c(Crc32c(file.payload()));
  std::string bytes;
  if (!file.SerializeToString(&bytes)) {
    return absl::InternalError(absl::StrCat("checkpoint '", path, "': cannot serialize"));
  }
  return WriteFileAtomic(path, bytes);
}

absl::Status ReadCheckpoint(const std::string& path, google::protobuf::Message* payload) {
  payload->Clear();
  absl::StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  auto loss = [&path](const std::string& why) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "': ", why));
  };
  v1::CheckpointFile file;
  if (bytes->empty()) return loss("file is empty");
  if (!file.ParseFromString(*bytes)) return loss("not a checkpoint file or truncated");
  if (file.magic() != kCheckpointMagic) {
    return loss("not a DEHP checkpoint (bad magic) or truncated");
  }
  if (file.format_version() != kCheckpointFormatVersion) {
    return absl::FailedPreconditionError(absl::StrCat(
        "checkpoint '", path, "': format version ", file.format_version(),
        " is not supported (this build reads version ", kCheckpointFormatVersion, ")"));
  }
  if (file.payload_type() != payload->GetDescriptor()->full_name()) {
    return absl::FailedPreconditionError(absl::StrCat("checkpoint '", path, "': holds a ",
                                                      file.payload_type(), ", expected a ",
                                                      payload->GetDescriptor()->full_name()));
  }
  const uint32_t crc = Crc32c(file.payload());
  if (crc != file.payload_crc32c()) {
    return loss(
        absl::StrFormat("checksum mismatch (stored %08x, computed %08x): the file is "
                        "corrupted or truncated",
                        file.payload_crc32c(), crc));
  }
  if (!payload->ParseFromString(file.payload())) {
    payload->Clear();
    return loss("payload does not parse");
  }
  return absl::OkStatus();
}

}  // namespace dehp
