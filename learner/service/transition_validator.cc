#include "learner/service/transition_validator.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/dehp/obs_bounds.h"

namespace dehp::service {
namespace {

bool AllFinite(const google::protobuf::RepeatedField<float>& v) {
  for (float x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

// The first dimension of v outside [lo, hi], or -1.
int OutOfBounds(const google::protobuf::RepeatedField<float>& v, const std::vector<float>& lo,
                const std::vector<float>& hi) {
  for (int i = 0; i < v.size(); ++i) {
    if (!(v[i] >= lo[i] && v[i] <= hi[i])) return i;
  }
  return -1;
}

absl::Status ValidateOne(const v1::ChunkTransitionProto& t, const TransitionShape& shape,
                         int64_t current_version) {
  const int chunk_dim = shape.chunk_size();
  if (t.obs_size() != shape.obs_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("obs has ", t.obs_size(), " floats, expected ", shape.obs_dim));
  }
  if (t.next_obs_size() != shape.obs_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("next_obs has ", t.next_obs_size(), " floats, expected ", shape.obs_dim));
  }
  if (t.chunk_size() != chunk_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("chunk has ", t.chunk_size(), " floats, expected H*A = ", chunk_dim));
  }
  if (!AllFinite(t.obs()) || !AllFinite(t.next_obs()) || !AllFinite(t.chunk())) {
    return absl::InvalidArgumentError("obs, next_obs or chunk holds NaN or Inf");
  }
  if (t.h() < 1 || t.h() > shape.horizon) {
    return absl::InvalidArgumentError(
        absl::StrCat("h = ", t.h(), " is outside 1..", shape.horizon));
  }
  if (t.executed() < 1 || t.executed() > t.h()) {
    return absl::InvalidArgumentError(
        absl::StrCat("executed = ", t.executed(), " is outside 1..h = ", t.h()));
  }
  if (!std::isfinite(t.logp_old()) || t.logp_old() > 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("logp_old = ", t.logp_old(), " is not a finite log-probability"));
  }
  if (!std::isfinite(t.reward_disc())) {
    return absl::InvalidArgumentError("reward_disc is not finite");
  }
  if (!shape.obs_lo.empty()) {
    for (const auto* v : {&t.obs(), &t.next_obs()}) {
      const int i = OutOfBounds(*v, shape.obs_lo, shape.obs_hi);
      if (i >= 0) {
        return absl::InvalidArgumentError(
            absl::StrCat(v == &t.obs() ? "obs" : "next_obs", "[", i, "] = ", (*v)[i],
                         " is outside the sane range [", shape.obs_lo[i], ", ", shape.obs_hi[i],
                         "] (the policy's normaliser, widened)"));
      }
    }
  }
  if (shape.chunk_bound > 0) {
    for (int i = 0; i < t.chunk_size(); ++i) {
      if (!(std::abs(t.chunk(i)) <= shape.chunk_bound)) {
        return absl::InvalidArgumentError(absl::StrCat("chunk[", i, "] = ", t.chunk(i),
                                                       " is outside the normalised range +-",
                                                       shape.chunk_bound));
      }
    }
  }
  if (shape.reward_max > shape.reward_min) {
    // executed steps of per-step reward in [min, max], discounted by gamma <= 1.
    const double lo = std::min(0.0, t.executed() * shape.reward_min) - 1e-6;
    const double hi = std::max(0.0, t.executed() * shape.reward_max) + 1e-6;
    if (!(t.reward_disc() >= lo && t.reward_disc() <= hi)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "reward_disc = ", t.reward_disc(), " is outside [", lo, ", ", hi, "] (", t.executed(),
          " steps of reward in [", shape.reward_min, ", ", shape.reward_max, "])"));
    }
  }
  if (shape.num_stages > 0 && (t.stages_done() < 0 || t.stages_done() > shape.num_stages)) {
    return absl::InvalidArgumentError(
        absl::StrCat("stages_done = ", t.stages_done(), " is outside 0..", shape.num_stages));
  }
  if (t.t_start() < 0 || t.chunk_index() < 0 || t.episode_id() < 0) {
    return absl::InvalidArgumentError("t_start, chunk_index and episode_id must be >= 0");
  }
  if (shape.max_steps > 0 && t.t_start() + t.executed() > shape.max_steps) {
    return absl::InvalidArgumentError(
        absl::StrCat("t_start + executed = ", t.t_start() + t.executed(),
                     " is past the episode limit ", shape.max_steps));
  }
  if (t.env_id() < 0 || t.env_id() >= shape.envs) {
    return absl::InvalidArgumentError(
        absl::StrCat("env_id = ", t.env_id(), " is outside 0..", shape.envs - 1));
  }
  if (t.policy_version() < 0 || t.policy_version() > current_version) {
    return absl::InvalidArgumentError(absl::StrCat("policy_version = ", t.policy_version(),
                                                   " is not in 0..", current_version,
                                                   " (the learner's current version)"));
  }
  return absl::OkStatus();
}

absl::Status ValidateSummary(const v1::IterationSummary& s, const TransitionShape& shape) {
  // Far above what any actor reports per iteration, far below overflow.
  constexpr int64_t kMaxCount = int64_t{1} << 40;
  if (s.episodes() < 0 || s.episodes() > kMaxCount || s.env_steps() < 0 ||
      s.env_steps() > kMaxCount) {
    return absl::InvalidArgumentError(absl::StrCat("summary: episodes = ", s.episodes(),
                                                   " or env_steps = ", s.env_steps(),
                                                   " is negative or absurd"));
  }
  if (s.successes() < 0 || s.successes() > s.episodes()) {
    return absl::InvalidArgumentError(absl::StrCat("summary: successes = ", s.successes(),
                                                   " is outside 0..episodes = ", s.episodes()));
  }
  if (!(s.stage_fraction_sum() >= 0 && s.stage_fraction_sum() <= s.episodes() + 1e-6)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "summary: stage_fraction_sum = ", s.stage_fraction_sum(), " is outside 0..", s.episodes()));
  }
  if (shape.num_stages > 0 && s.stage_episodes_size() > shape.num_stages) {
    return absl::InvalidArgumentError(absl::StrCat(
        "summary: ", s.stage_episodes_size(), " stage counts for ", shape.num_stages, " stages"));
  }
  for (int64_t n : s.stage_episodes()) {
    if (n < 0 || n > s.episodes()) {
      return absl::InvalidArgumentError(absl::StrCat("summary: a stage count of ", n,
                                                     " is outside 0..episodes = ", s.episodes()));
    }
  }
  return absl::OkStatus();
}

}  // namespace

void SetValueBounds(const v1::NormStats& norm, double margin, TransitionShape* shape) {
  // common/dehp/obs_bounds.h: the rule an actor's envs also end episodes by
  const std::vector<float> min(norm.obs_min().begin(), norm.obs_min().end());
  const std::vector<float> max(norm.obs_max().begin(), norm.obs_max().end());
  ObsBounds b = SaneObsBounds(min, max, margin);
  shape->obs_lo = std::move(b.lo);
  shape->obs_hi = std::move(b.hi);
  shape->chunk_bound = 4.0f;
}

absl::Status ValidateBatch(const v1::TransitionBatch& batch, const TransitionShape& shape,
                           int64_t current_version) {
  if (batch.has_summary()) {
    const absl::Status s = ValidateSummary(batch.summary(), shape);
    if (!s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("batch ", batch.sequence(), ", ", s.message()));
    }
  }
  if (batch.iteration_end() &&
      (batch.iteration_version() < 0 || batch.iteration_version() > current_version)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "iteration_version = ", batch.iteration_version(), " is not in 0..", current_version));
  }
  for (int k = 0; k < batch.transitions_size(); ++k) {
    const absl::Status s = ValidateOne(batch.transitions(k), shape, current_version);
    if (!s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("batch ", batch.sequence(), ", transition ", k, ": ", s.message()));
    }
  }
  return absl::OkStatus();
}

}  // namespace dehp::service
