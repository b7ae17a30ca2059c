#include "learner/service/transition_validator.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace dehp::service {
namespace {

bool AllFinite(const google::protobuf::RepeatedField<float>& v) {
  for (float x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

absl::Status ValidateOne(const v1::ChunkTransitionProto& t, const TransitionShape& shape,
                         int64_t current_version) {
  const int chunk_dim = shape.horizon * shape.action_dim;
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

}  // namespace

absl::Status ValidateBatch(const v1::TransitionBatch& batch, const TransitionShape& shape,
                           int64_t current_version) {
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

ChunkTransition FromProto(const v1::ChunkTransitionProto& p) {
  ChunkTransition c;
  c.env = p.env_id();
  c.episode = p.episode_id();
  c.chunk_index = p.chunk_index();
  c.t_start = p.t_start();
  c.obs.assign(p.obs().begin(), p.obs().end());
  c.chunk_n.assign(p.chunk().begin(), p.chunk().end());
  c.h = p.h();
  c.executed = p.executed();
  c.logp = p.logp_old();
  c.reward = p.reward_disc();
  c.terminated = p.terminal();
  c.truncated = p.truncated();
  c.stages_done = p.stages_done();
  c.next_obs.assign(p.next_obs().begin(), p.next_obs().end());
  c.policy_version = p.policy_version();
  return c;
}

}  // namespace dehp::service
