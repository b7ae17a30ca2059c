// Defaults of a DEHP TrainConfig (dehp.proto), resolved in one place so that
// the distributed learner and its actors agree on what a run collects.
// Mirrors tools/dehp/train_local.cc's resolution.
#ifndef DEHP_COMMON_DEHP_TRAIN_CONFIG_H_
#define DEHP_COMMON_DEHP_TRAIN_CONFIG_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "common/text_config.h"
#include "dehp/v1/dehp.pb.h"

namespace dehp {

inline v1::TrainConfig ResolveTrainConfig(v1::TrainConfig c) {
  if (!c.has_envs()) c.set_envs(32);
  if (!c.has_steps_per_env()) c.set_steps_per_env(64);
  if (!c.has_iterations()) c.set_iterations(50);
  if (!c.has_eval_every() || c.eval_every() == 0) c.set_eval_every(10);
  if (!c.has_eval_episodes()) c.set_eval_episodes(100);
  if (!c.has_checkpoint_every()) c.set_checkpoint_every(5);
  if (!c.has_keep_checkpoints()) c.set_keep_checkpoints(3);
  if (!c.has_seed() || c.seed() == 0) c.set_seed(1);
  if (c.mode() == v1::TrainConfig::MODE_UNSPECIFIED) c.set_mode(v1::TrainConfig::SYNC);
  if (c.mode() == v1::TrainConfig::SYNC) {
    c.set_max_policy_lag(0);
  } else if (!c.has_max_policy_lag()) {
    c.set_max_policy_lag(2);
  }
  if (!c.has_chunks_per_iteration()) c.set_chunks_per_iteration(0);
  return c;
}

inline bool IsAsync(const v1::TrainConfig& c) { return c.mode() == v1::TrainConfig::ASYNC; }

// "sync" or "async": the mode's name in flags, logs and the wire.
inline const char* ModeName(v1::TrainConfig::Mode mode) {
  return mode == v1::TrainConfig::ASYNC ? "async" : "sync";
}

// Command-line values that replace a config file's fields (unset: the file's).
struct TrainConfigOverrides {
  std::string mode;                   // "sync" or "async"; "" keeps the file's
  int max_policy_lag = -1;            // < 0 keeps the file's
  int64_t chunks_per_iteration = -1;  // < 0 keeps the file's
};

// OK unless a field set in c is outside its range (dehp.proto); the error
// names `what` (the config file) and the field.
inline absl::Status ValidateTrainConfig(const v1::TrainConfig& c, const std::string& what) {
  auto check = [&what](bool has, int64_t v, int64_t lo, int64_t hi, const char* field) {
    if (!has || (v >= lo && v <= hi)) return absl::OkStatus();
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": ", field, " must be in ", lo, "..", hi, ", got ", v));
  };
  for (const absl::Status& s : {
           check(c.has_envs(), c.envs(), 1, 4096, "envs"),
           check(c.has_steps_per_env(), c.steps_per_env(), 1, 1000000, "steps_per_env"),
           check(c.has_iterations(), c.iterations(), 1, 100000000, "iterations"),
           check(c.has_eval_episodes(), c.eval_episodes(), 1, 1000000, "eval_episodes"),
           check(c.has_checkpoint_every(), c.checkpoint_every(), 1, 100000000, "checkpoint_every"),
           check(c.has_keep_checkpoints(), c.keep_checkpoints(), 1, 1000, "keep_checkpoints"),
           check(c.has_max_policy_lag(), c.max_policy_lag(), 0, 1000, "max_policy_lag"),
           check(c.has_chunks_per_iteration(), c.chunks_per_iteration(), 0, 1000000000,
                 "chunks_per_iteration"),
       }) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

// The one way a run's config is read: the textproto at `path` ("" = every
// default), then the command line's overrides, its ranges checked with the
// file (or flag) named in any refusal, then resolved. Used by dehp-learner,
// dehp train, train-local and the benches.
inline absl::StatusOr<v1::TrainConfig> LoadTrainConfig(const std::string& path,
                                                       const TrainConfigOverrides& flags = {}) {
  v1::TrainConfig c;
  if (!path.empty()) {
    absl::Status s = LoadTextConfig(path, &c);
    if (!s.ok()) return s;
    s = ValidateTrainConfig(c, absl::StrCat("train config '", path, "'"));
    if (!s.ok()) return s;
  }
  if (flags.mode == "sync") {
    c.set_mode(v1::TrainConfig::SYNC);
  } else if (flags.mode == "async") {
    c.set_mode(v1::TrainConfig::ASYNC);
  } else if (!flags.mode.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("--mode=", flags.mode, ": use sync or async"));
  }
  if (flags.max_policy_lag >= 0) c.set_max_policy_lag(flags.max_policy_lag);
  if (flags.chunks_per_iteration >= 0) c.set_chunks_per_iteration(flags.chunks_per_iteration);
  const absl::Status s = ValidateTrainConfig(c, "the command line");
  if (!s.ok()) return s;
  return ResolveTrainConfig(c);
}

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_TRAIN_CONFIG_H_
