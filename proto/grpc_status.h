// The one place where gRPC and Abseil statuses are converted (STYLE.md,
// habit 2). The numeric codes of the two enums are identical by design.
#ifndef DEHP_PROTO_GRPC_STATUS_H_
#define DEHP_PROTO_GRPC_STATUS_H_

#include <string>

#include "absl/status/status.h"
#include "grpcpp/support/status.h"

namespace dehp {

inline grpc::Status ToGrpcStatus(const absl::Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

inline absl::Status FromGrpcStatus(const grpc::Status& s) {
  if (s.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

// Transient transport failures a client retries: the learner is restarting
// (UNAVAILABLE) or the call was cut by a server shutdown (CANCELLED).
inline bool IsRetryable(const absl::Status& s) {
  return absl::IsUnavailable(s) || absl::IsCancelled(s);
}

}  // namespace dehp

#endif  // DEHP_PROTO_GRPC_STATUS_H_
