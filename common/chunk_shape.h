// The shape of a run's chunks: observation length, action length and H. One
// type for the task (actor::TaskSpec), the base policy (its model config),
// the horizon head, the learner (LearnerSpec), the transition checks
// (service::TransitionShape), the wire (RegisterRequest) and the checkpoints
// (LearnerCheckpoint, the policy file), with one validation and one message
// for a mismatch.
#ifndef DEHP_COMMON_CHUNK_SHAPE_H_
#define DEHP_COMMON_CHUNK_SHAPE_H_

#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "dehp/v1/dehp.pb.h"
#include "dehp/v1/policy.pb.h"
#include "dehp/v1/service.pb.h"

namespace dehp {

struct ChunkShape {
  int obs_dim = 0;     // observation vector length
  int action_dim = 0;  // A: one action's length
  int horizon = 0;     // H: actions per chunk

  // Floats in one chunk: H x A.
  int chunk_size() const { return horizon * action_dim; }
  // "obs 49, action 7, H 16"
  std::string ToString() const;

  friend bool operator==(const ChunkShape& a, const ChunkShape& b) {
    return a.obs_dim == b.obs_dim && a.action_dim == b.action_dim && a.horizon == b.horizon;
  }
  friend bool operator!=(const ChunkShape& a, const ChunkShape& b) { return !(a == b); }
};

// The ranges every component accepts: obs_dim in 1..kMaxObsDim, action_dim in
// 1..kMaxActionDim, H in 1..kMaxHorizon. The bounds keep a hostile message or
// a corrupt file from asking for gigabytes.
inline constexpr int kMaxObsDim = 4096;
inline constexpr int kMaxActionDim = 256;
inline constexpr int kMaxHorizon = 256;

// OK, or INVALID_ARGUMENT naming `what` (e.g. "policy file 'p.ckpt'") and the
// field that is out of range.
absl::Status ValidateChunkShape(const ChunkShape& shape, absl::string_view what);

// OK if a == b, else INVALID_ARGUMENT: "<what_a> has obs 49, action 7, H 16
// but <what_b> has obs 44, action 7, H 16".
absl::Status CheckSameChunkShape(const ChunkShape& a, absl::string_view what_a, const ChunkShape& b,
                                 absl::string_view what_b);

ChunkShape FromProto(const v1::ChunkShape& p);
v1::ChunkShape ToProto(const ChunkShape& s);

// The messages that carry a shape (DiffusionMlpConfig, RegisterRequest,
// LearnerCheckpoint) held it, before ChunkShape, as three top-level fields,
// now deprecated: files and actors of that time still send them. These two
// functions are the only readers of those fields.
//
// The shape a message carries: its `shape`, or else the legacy fields.
ChunkShape ChunkShapeOf(const v1::DiffusionMlpConfig& m);
ChunkShape ChunkShapeOf(const v1::RegisterRequest& m);
ChunkShape ChunkShapeOf(const v1::LearnerCheckpoint& m);
// Moves the legacy fields, if `shape` is absent, into `shape` and clears
// them, so that a message written again carries `shape` only.
void ResolveChunkShape(v1::DiffusionMlpConfig* m);
void ResolveChunkShape(v1::RegisterRequest* m);
void ResolveChunkShape(v1::LearnerCheckpoint* m);

}  // namespace dehp

#endif  // DEHP_COMMON_CHUNK_SHAPE_H_
