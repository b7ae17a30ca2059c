// A sync-mode actor: register → subscribe to weights → per head version v,
// collect one iteration (CollectIteration, seeded by ActorIterationSeed) with
// the head's weights, stream it with acks, wait for version v+1. When the
// learner goes away (UNAVAILABLE / CANCELLED) it reconnects with exponential
// backoff, registers again and continues at the learner's version; any
// other error ends Run.
#ifndef DEHP_ACTOR_CLIENT_SYNC_ACTOR_H_
#define DEHP_ACTOR_CLIENT_SYNC_ACTOR_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "actor/task.h"
#include "common/diffusion/policy.h"
#include "common/thread_pool.h"
#include "dehp/v1/service.grpc.pb.h"

namespace dehp::actor {

struct SyncActorOptions {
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
};

class SyncActor {
 public:
  // All pointers are borrowed.
  SyncActor(const SyncActorOptions& options, const Task* task,
            const diffusion::DiffusionPolicy* policy, ThreadPool* pool,
            std::shared_ptr<grpc::Channel> channel);

  // Runs until the learner reports that training is done (OK) or a
  // non-retryable error.
  absl::Status Run();

 private:
  // One connection's lifetime: OK means training is done.
  absl::Status Session(bool* registered);

  const SyncActorOptions options_;
  const Task* task_;
  const diffusion::DiffusionPolicy* policy_;
  ThreadPool* pool_;
  std::unique_ptr<v1::Learner::Stub> stub_;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_CLIENT_SYNC_ACTOR_H_
