#include "common/chunk_shape.h"

#include "absl/strings/str_cat.h"

namespace dehp {

std::string ChunkShape::ToString() const {
  return absl::StrCat("obs ", obs_dim, ", action ", action_dim, ", H ", horizon);
}

absl::Status ValidateChunkShape(const ChunkShape& s, absl::string_view what) {
  auto check = [&](const char* name, int v, int max) -> absl::Status {
    if (v >= 1 && v <= max) return absl::OkStatus();
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": ", name, " must be in 1..", max, ", got ", v));
  };
  absl::Status st = check("obs_dim", s.obs_dim, kMaxObsDim);
  if (st.ok()) st = check("action_dim", s.action_dim, kMaxActionDim);
  if (st.ok()) st = check("horizon", s.horizon, kMaxHorizon);
  return st;
}

absl::Status CheckSameChunkShape(const ChunkShape& a, absl::string_view what_a, const ChunkShape& b,
                                 absl::string_view what_b) {
  if (a == b) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat(what_a, " has ", a.ToString(), " but ", what_b, " has ", b.ToString()));
}

ChunkShape FromProto(const v1::ChunkShape& p) { return {p.obs_dim(), p.action_dim(), p.horizon()}; }

v1::ChunkShape ToProto(const ChunkShape& s) {
  v1::ChunkShape p;
  p.set_obs_dim(s.obs_dim);
  p.set_action_dim(s.action_dim);
  p.set_horizon(s.horizon);
  return p;
}

// The only reader of the three legacy fields.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
namespace {

template <class Message>
ChunkShape ShapeOrLegacy(const Message& m) {
  if (m.has_shape()) return FromProto(m.shape());
  return {m.obs_dim(), m.action_dim(), m.horizon()};
}

template <class Message>
void MoveLegacyIntoShape(Message* m) {
  if (!m->has_shape() && (m->obs_dim() != 0 || m->action_dim() != 0 || m->horizon() != 0)) {
    *m->mutable_shape() = ToProto(ShapeOrLegacy(*m));
  }
  m->clear_obs_dim();
  m->clear_action_dim();
  m->clear_horizon();
}

}  // namespace

ChunkShape ChunkShapeOf(const v1::DiffusionMlpConfig& m) { return ShapeOrLegacy(m); }
ChunkShape ChunkShapeOf(const v1::RegisterRequest& m) { return ShapeOrLegacy(m); }
ChunkShape ChunkShapeOf(const v1::LearnerCheckpoint& m) { return ShapeOrLegacy(m); }
void ResolveChunkShape(v1::DiffusionMlpConfig* m) { MoveLegacyIntoShape(m); }
void ResolveChunkShape(v1::RegisterRequest* m) { MoveLegacyIntoShape(m); }
void ResolveChunkShape(v1::LearnerCheckpoint* m) { MoveLegacyIntoShape(m); }
#pragma GCC diagnostic pop

}  // namespace dehp
