// The wire form of a chunk transition (service.proto's ChunkTransitionProto)
// and back, in one place: the actor encodes what it collected, the learner
// decodes what it validated (learner/service/transition_validator.h). A
// round trip is exact.
#ifndef DEHP_COMMON_DEHP_TRANSITION_CODEC_H_
#define DEHP_COMMON_DEHP_TRANSITION_CODEC_H_

#include "common/dehp/chunk_transition.h"
#include "dehp/v1/service.pb.h"

namespace dehp {

v1::ChunkTransitionProto EncodeTransition(const ChunkTransition& c);
ChunkTransition DecodeTransition(const v1::ChunkTransitionProto& p);

}  // namespace dehp

#endif  // DEHP_COMMON_DEHP_TRANSITION_CODEC_H_
