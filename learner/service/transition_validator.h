// Checks every transition an actor sends before the learner buffers it, and
// decodes the wire form into ChunkTransition. A bad transition is the
// sender's bug: the batch is refused with INVALID_ARGUMENT naming it, and
// nothing of that batch reaches the learner.
#ifndef DEHP_LEARNER_SERVICE_TRANSITION_VALIDATOR_H_
#define DEHP_LEARNER_SERVICE_TRANSITION_VALIDATOR_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "common/chunk_shape.h"
#include "common/dehp/chunk_transition.h"
#include "dehp/v1/policy.pb.h"
#include "dehp/v1/service.pb.h"

namespace dehp::service {

// The shapes every transition of the run must have, and the bounds its
// values must keep: finite but absurd values (an observation of 1e30) would
// otherwise pass and poison the critic. A bound left at its default is not
// checked.
// The run's chunk shape (common/chunk_shape.h), and the bounds.
struct TransitionShape : ChunkShape {
  int envs = 0;                               // env ids are 0..envs-1 within an actor
  int num_stages = 0;                         // stages_done in 0..num_stages (0: unchecked)
  int max_steps = 0;                          // t_start + executed <= max_steps (0: unchecked)
  std::vector<float> obs_lo, obs_hi;          // per dimension, obs and next_obs (empty: unchecked)
  float chunk_bound = 0.0f;                   // |normalised chunk| <= chunk_bound (0: unchecked)
  double reward_min = 0.0, reward_max = 0.0;  // per env step (min == max: unchecked)
};

// Per-dimension observation bounds from a policy's normaliser (the demos'
// min/max): [min - margin * range - 100, max + margin * range + 100]. A
// rollout leaves the demonstrations' range (a quaternion changes sign, a
// knocked peg moves fast), so the bounds are generous (margin ranges plus
// 100 raw units); what they refuse is absurd (1e30). The normalised chunk is
// bounded by 4 (the sampler clips x0 to 1).
void SetValueBounds(const v1::NormStats& norm, double margin, TransitionShape* shape);

// INVALID_ARGUMENT unless every transition has the run's shapes, finite
// floats within the shape's bounds, 1 <= executed <= h <= H, logp_old <= 0,
// a discounted reward that executed steps of per-step reward in
// [reward_min, reward_max] can give, stages_done and t_start in range, an
// env id in range and a policy_version in [0, current_version]; and unless
// the batch's episode summary is consistent (counts >= 0, successes and
// per-stage counts <= episodes, the stage fraction in [0, episodes]).
absl::Status ValidateBatch(const v1::TransitionBatch& batch, const TransitionShape& shape,
                           int64_t current_version);

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_TRANSITION_VALIDATOR_H_
