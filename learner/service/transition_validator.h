// Checks every transition an actor sends before the learner buffers it, and
// decodes the wire form into ChunkTransition. A bad transition is the
// sender's bug: the batch is refused with INVALID_ARGUMENT naming it, and
// nothing of that batch reaches the learner.
#ifndef DEHP_LEARNER_SERVICE_TRANSITION_VALIDATOR_H_
#define DEHP_LEARNER_SERVICE_TRANSITION_VALIDATOR_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "common/dehp/chunk_transition.h"
#include "dehp/v1/service.pb.h"

namespace dehp::service {

// The shapes every transition of the run must have.
struct TransitionShape {
  int obs_dim = 0;
  int action_dim = 0;
  int horizon = 0;  // H
  int envs = 0;     // env ids are 0..envs-1 within an actor
};

// INVALID_ARGUMENT unless every transition has the run's shapes, finite
// floats, 1 <= executed <= h <= H, logp_old <= 0, an env id in range and a
// policy_version in [0, current_version].
absl::Status ValidateBatch(const v1::TransitionBatch& batch, const TransitionShape& shape,
                           int64_t current_version);

// The wire form of a validated transition.
ChunkTransition FromProto(const v1::ChunkTransitionProto& p);

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_TRANSITION_VALIDATOR_H_
