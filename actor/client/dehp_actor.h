// A DEHP actor process's client loop: register → subscribe to weights →
// collect and stream chunk transitions, in the learner's mode:
//   sync:  per head version v, collect one iteration (CollectIteration,
//          seeded by ActorIterationSeed) with v's weights, stream it, wait
//          for version v+1;
//   async: run the envs continuously, load the newest weights between
//          decisions, stream every batch_size chunks (each carries the
//          version that chose its h), never wait for the learner.
// Batches go through an Outbox: when the learner goes away (UNAVAILABLE /
// CANCELLED) the actor reconnects with exponential backoff and jitter,
// registers again and re-sends what was not acknowledged (the learner
// drops re-sends it already has); if the learner itself restarted (its
// incarnation changed) the sync actor collects the current version again.
// Any other error ends Run.
#ifndef DEHP_ACTOR_CLIENT_DEHP_ACTOR_H_
#define DEHP_ACTOR_CLIENT_DEHP_ACTOR_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "actor/batched_envs.h"
#include "actor/client/learner_client.h"
#include "actor/rollout.h"
#include "actor/task.h"
#include "common/dehp/execution_horizon_head.h"
#include "common/diffusion/policy.h"
#include "common/thread_pool.h"
#include "dehp/v1/service.grpc.pb.h"

namespace dehp::actor {

struct DehpActorOptions {
  std::string actor_id;
  uint64_t incarnation = 0;  // new per process start
  uint32_t base_policy_crc32c = 0;
  int batch_size = 256;  // transitions per TransitionBatch
  absl::Duration initial_backoff = absl::Milliseconds(100);
  absl::Duration max_backoff = absl::Seconds(5);
  // Give up after the learner has been unreachable this long in a row.
  absl::Duration give_up_after = absl::Minutes(5);
  // When set, the learner's (resolved) run config must equal it.
  std::optional<v1::TrainConfig> expected_config;
  std::string token;  // bearer token for every call
  // Heartbeat period when the learner does not say (older learners).
  absl::Duration default_heartbeat = absl::Seconds(10);
};

class DehpActor {
 public:
  // All pointers are borrowed.
  DehpActor(const DehpActorOptions& options, const Task* task,
            const diffusion::DiffusionPolicy* policy, ThreadPool* pool,
            std::shared_ptr<grpc::Channel> channel);
  ~DehpActor();

  // Runs until the learner reports that training is done (OK) or a
  // non-retryable error.
  absl::Status Run();

 private:
  // One connection's lifetime: OK means training is done.
  absl::Status Session(bool* registered);
  absl::Status SyncLoop(const v1::RegisterResponse& reg, WeightsSubscription* weights,
                        TransitionStream* stream);
  absl::Status AsyncLoop(const v1::RegisterResponse& reg, WeightsSubscription* weights,
                         TransitionStream* stream);
  // Loads w into head_ unless it already holds that version.
  absl::Status Load(const v1::HeadWeights& w);
  // An empty batch: tells the learner this actor is alive while it has
  // nothing to send.
  absl::Status Heartbeat(TransitionStream* stream);

  const DehpActorOptions options_;
  const Task* task_;
  const diffusion::DiffusionPolicy* policy_;
  ThreadPool* pool_;
  std::unique_ptr<v1::Learner::Stub> stub_;

  // Kept across reconnects.
  Outbox outbox_;
  uint64_t learner_incarnation_ = 0;
  int64_t collected_version_ = -1;  // sync: newest version whose iteration is in outbox_ or acked
  std::unique_ptr<ExecutionHorizonHead<float>> head_;
  int64_t loaded_version_ = -1;
  absl::Duration heartbeat_;  // from the learner's RegisterResponse
  // async: the envs keep running across reconnects.
  std::unique_ptr<BatchedEnvs> envs_;
  std::unique_ptr<Rollout> rollout_;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_CLIENT_DEHP_ACTOR_H_
