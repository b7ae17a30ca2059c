// The sync-mode ingest buffer: which actors are registered (one incarnation
// each), and the chunks they sent for the current head version, until the
// training loop takes them as one iteration.
//
// An iteration is ready when `expected_actors` actors (all registered ones
// if 0) have ended their iteration for the current version, or when
// `chunks_per_iteration` (if > 0) or `max_chunks` chunks are buffered.
// Chunks of an older version, or of the current one after its iteration was
// taken, are stale: counted and dropped (strictly on-policy). Thread-safe.
#ifndef DEHP_LEARNER_SERVICE_ITERATION_BUFFER_H_
#define DEHP_LEARNER_SERVICE_ITERATION_BUFFER_H_

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/dehp/chunk_transition.h"
#include "dehp/v1/service.pb.h"

namespace dehp::service {

struct IterationBufferOptions {
  int expected_actors = 0;
  int64_t chunks_per_iteration = 0;
  int64_t max_chunks = 1 << 20;
  int envs_per_actor = 1;  // env ids are remapped to rank * envs_per_actor + env
};

// One iteration's data, in a deterministic order: actors sorted by id, each
// actor's chunks in the order it sent them.
struct Iteration {
  int64_t version = 0;
  std::vector<ChunkTransition> transitions;
  v1::IterationSummary summary;  // summed over actors
  std::vector<std::string> actors;
};

struct ActorInfo {
  std::string id;
  uint64_t incarnation = 0;
  absl::Time last_seen;
  int64_t chunks = 0;
  int64_t last_version = -1;
};

class IterationBuffer {
 public:
  IterationBuffer(const IterationBufferOptions& options, int64_t version);

  // Registers actor_id; a new incarnation replaces the old one and drops
  // what the old one sent for the current version (the new process collects
  // that iteration again).
  void Register(const std::string& actor_id, uint64_t incarnation);

  enum class OfferResult { kAccepted, kFull };
  struct OfferOutcome {
    OfferResult result = OfferResult::kAccepted;
    int accepted = 0;
    int stale = 0;
    int64_t version = 0;
  };
  // Buffers a validated batch. INVALID_ARGUMENT for an unknown actor or
  // incarnation; UNAVAILABLE after Close. kFull takes nothing and keeps
  // `on_space` (keyed by `waiter`) to be run once, outside any lock, when
  // space frees or the buffer closes; the caller then offers again.
  absl::StatusOr<OfferOutcome> Offer(const v1::TransitionBatch& batch,
                                     std::vector<ChunkTransition> decoded, const void* waiter,
                                     std::function<void()> on_space);
  // Forgets waiter's pending on_space; true if it was still pending (so it
  // will never run).
  bool CancelWait(const void* waiter);

  // Blocks until an iteration is ready (true, *out filled), the buffer is
  // closed (false) or timeout passes (false).
  bool TakeIteration(absl::Duration timeout, Iteration* out);
  // The learner produced `version`: chunks of it are accepted from now on.
  void Advance(int64_t version);
  // Stops accepting chunks and wakes every waiter and TakeIteration.
  void Close();

  int64_t version() const;
  bool closed() const;
  int64_t stale_chunks() const;
  int64_t buffered_chunks() const;
  std::vector<ActorInfo> actors() const;

 private:
  struct PerActor {
    ActorInfo info;
    std::vector<ChunkTransition> chunks;  // current version, in arrival order
    bool iteration_ended = false;
    v1::IterationSummary summary;
  };

  bool ReadyLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::vector<std::function<void()>> TakeWaitersLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void ResetCurrentLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const IterationBufferOptions options_;
  mutable absl::Mutex mu_;
  int64_t version_ ABSL_GUARDED_BY(mu_);
  bool taken_ ABSL_GUARDED_BY(mu_) = false;  // the current version's iteration was taken
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
  int64_t buffered_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t stale_ ABSL_GUARDED_BY(mu_) = 0;
  std::map<std::string, PerActor> actors_ ABSL_GUARDED_BY(mu_);
  std::map<const void*, std::function<void()>> waiters_ ABSL_GUARDED_BY(mu_);
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_ITERATION_BUFFER_H_
