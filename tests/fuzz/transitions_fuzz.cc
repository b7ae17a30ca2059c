// Fuzzes what a hostile actor controls: the bytes of a TransitionBatch.
// Whatever they are, the learner must refuse them or accept only values
// within the run's bounds, never crash, and never let a non-finite value
// into the head or the critic after learning from them.
#include <cstddef>
#include <cstdint>

#include "common/dehp/transition_codec.h"
#include "learner/service/iteration_buffer.h"
#include "learner/service/transition_validator.h"
#include "tests/fuzz/fuzz_common.h"

namespace dehp::fuzz {
namespace {

constexpr int64_t kVersion = 5;

service::TransitionShape Shape() {
  service::TransitionShape s;
  s.obs_dim = kObsDim;
  s.action_dim = kActionDim;
  s.horizon = kHorizon;
  s.envs = 8;
  s.num_stages = 3;
  s.max_steps = 100;
  s.obs_lo.assign(kObsDim, -10.0f);
  s.obs_hi.assign(kObsDim, 10.0f);
  s.chunk_bound = 4.0f;
  s.reward_min = 0.0;
  s.reward_max = 1.0;
  return s;
}

void CheckAccepted(const ChunkTransition& c, const service::TransitionShape& s) {
  Require(static_cast<int>(c.obs.size()) == s.obs_dim, "obs width");
  Require(static_cast<int>(c.next_obs.size()) == s.obs_dim, "next_obs width");
  Require(static_cast<int>(c.chunk_n.size()) == s.chunk_size(), "chunk width");
  for (int i = 0; i < s.obs_dim; ++i) {
    Require(c.obs[i] >= s.obs_lo[i] && c.obs[i] <= s.obs_hi[i], "obs within bounds");
    Require(c.next_obs[i] >= s.obs_lo[i] && c.next_obs[i] <= s.obs_hi[i], "next_obs bounds");
  }
  for (float x : c.chunk_n) Require(std::fabs(x) <= s.chunk_bound, "chunk within bounds");
  Require(c.executed >= 1 && c.executed <= c.h && c.h <= s.horizon, "1 <= executed <= h <= H");
  Require(std::isfinite(c.logp) && c.logp <= 0, "logp finite and <= 0");
  Require(std::isfinite(c.reward), "reward finite");
  Require(c.env >= 0 && c.env < s.envs, "env id in range");
  Require(c.stages_done >= 0 && c.stages_done <= s.num_stages, "stages in range");
  Require(c.t_start >= 0 && c.t_start + c.executed <= s.max_steps, "t_start in range");
}

}  // namespace
}  // namespace dehp::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dehp;
  v1::TransitionBatch batch;
  if (!batch.ParseFromArray(data, static_cast<int>(size))) return 0;
  static const service::TransitionShape shape = fuzz::Shape();
  if (!service::ValidateBatch(batch, shape, fuzz::kVersion).ok()) return 0;
  std::vector<ChunkTransition> decoded;
  for (const auto& t : batch.transitions()) {
    decoded.push_back(DecodeTransition(t));
    fuzz::CheckAccepted(decoded.back(), shape);
  }
  // Through the buffer (sync, one actor), then one learning step.
  service::IterationBufferOptions o;
  o.expected_actors = 1;
  o.envs_per_actor = shape.envs;
  service::IterationBuffer buffer(o, fuzz::kVersion);
  fuzz::Require(buffer.Register(batch.actor_id(), batch.incarnation_id()).ok(), "register");
  absl::StatusOr<service::IterationBuffer::OfferOutcome> r =
      buffer.Offer(batch, decoded, nullptr, [] {});
  if (!r.ok()) return 0;  // e.g. an iteration_version the buffer does not take
  service::Iteration it;
  if (!buffer.TakeIteration(absl::ZeroDuration(), &it) || it.transitions.empty()) return 0;
  static std::unique_ptr<DehpLearner> learner = fuzz::TinyLearner();
  learner->Learn(it.transitions);
  fuzz::Require(fuzz::AllFinite(learner->head().parameters()), "head weights finite");
  fuzz::Require(fuzz::AllFinite(learner->critic().parameters()), "critic weights finite");
  return 0;
}
