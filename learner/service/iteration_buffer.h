// The learner's ingest buffer: which actors are registered (one incarnation
// each, with its last accepted batch sequence) and the chunks they sent,
// until the training loop takes them as one iteration.
//
// Sync mode: only chunks of the current head version are kept; an
// iteration is ready when `expected_actors` actors (all live registered
// ones if 0) have ended their iteration for the current version, or when
// `chunks_per_iteration` (if > 0) or `max_chunks` chunks are buffered.
// Chunks of an older version, or of the current one after its iteration was
// taken, are stale: counted and dropped (strictly on-policy).
//
// Async mode: chunks sampled by versions v - max_policy_lag .. v are kept
// (also across Advance, which drops those that fall out of the window); an
// iteration is ready at `chunks_per_iteration` chunks, or, when that is 0,
// at about the chunks of one sync iteration (AsyncIterationChunks), or as
// soon as an actor waits on buffer space.
//
// Sync mode also has a deadline: once `iteration_timeout` (if > 0) has passed
// since the version was published and at least one actor has ended its
// iteration, the iteration proceeds with the actors that delivered; what the
// others buffered for that version is dropped and counted as late.
//
// A batch whose sequence is not above the incarnation's last accepted one is
// a re-send: acked as duplicate, not buffered again. A new incarnation of an
// actor drops (and counts) what the old one buffered, but only once the old
// one is gone: an id whose incarnation is live (an open transitions stream,
// heard from within `actor_timeout`) is not taken over, except by a higher
// incarnation from the same authenticated client identity (mTLS). An actor
// not heard from for `actor_timeout` (actors send empty heartbeat batches
// while they collect or wait for weights) is evicted the same way, open
// stream or not; an actor waiting on buffer space is not silent. Only
// transitions count: a weights subscriber neither keeps an actor alive nor
// gates an iteration. Thread-safe.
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
  bool async = false;
  int max_policy_lag = 0;  // async only
  absl::Duration actor_timeout = absl::Seconds(60);
  absl::Duration iteration_timeout = absl::ZeroDuration();  // sync; 0: wait forever
  int expected_actors = 0;
  int64_t chunks_per_iteration = 0;
  // Async with chunks_per_iteration 0: the actors' steps_per_env (see
  // AsyncIterationChunks).
  int steps_per_env = 64;
  int64_t max_chunks = 1 << 20;
  // One actor may hold at most this many buffered chunks (0 = only the
  // global bound); an actor at its bound also makes the iteration ready, so
  // a fast actor cannot fill the buffer and starve the others.
  int64_t max_chunks_per_actor = 0;
  int envs_per_actor = 1;  // env ids are remapped to rank * envs_per_actor + env
  int max_actors = 0;      // registered actors at most (0: unbounded); see CanRegister
};

// One iteration's data, in a deterministic order: actors sorted by id, each
// actor's chunks in the order it sent them.
struct Iteration {
  int64_t version = 0;
  std::vector<ChunkTransition> transitions;
  v1::IterationSummary summary;  // summed over actors
  std::vector<std::string> actors;
  // Sync iterations taken at the deadline: the actors that had not ended
  // theirs (their chunks of this version were dropped).
  std::vector<std::string> late_actors;
};

struct ActorInfo {
  std::string id;
  uint64_t incarnation = 0;
  std::string address;  // peer of its latest Register
  absl::Time last_seen;
  int64_t chunks = 0;
  int64_t last_version = -1;
  int64_t dropped_chunks = 0;  // buffered by incarnations that died
  double chunks_per_second = 0.0;
  int open_streams = 0;  // StreamTransitions calls
  bool alive = true;
  std::string identity;  // authenticated client identity of its registration ("" without mTLS)
};

// Counters over the buffer's lifetime.
struct BufferCounters {
  int64_t stale_chunks = 0;
  int64_t duplicate_chunks = 0;
  int64_t dropped_incarnation_chunks = 0;
  int64_t evicted_actors = 0;
  int64_t late_chunks = 0;          // of actors that missed an iteration deadline
  int64_t deadline_iterations = 0;  // iterations taken at the deadline, without every actor
  int64_t refused_takeovers = 0;    // registrations of a live id, refused
  int64_t accepted_chunks = 0;
  double chunks_per_second = 0.0;  // accepted, over the last ~10 s
};

class IterationBuffer {
 public:
  IterationBuffer(const IterationBufferOptions& options, int64_t version);

  // Registers actor_id; a new incarnation replaces the old one and drops
  // what the old one buffered (the new process collects that data again).
  // ALREADY_EXISTS when actor_id's registered incarnation is another, live
  // one, unless `identity` is non-empty, equals the live one's and the new
  // incarnation is higher.
  absl::Status Register(const std::string& actor_id, uint64_t incarnation,
                        const std::string& address = "", const std::string& identity = "");
  // False when actor_id is new and max_actors are registered already.
  bool CanRegister(const std::string& actor_id) const;
  // An actor's StreamTransitions call opened or closed (a live actor holds
  // one; see Register).
  void StreamOpened(const std::string& actor_id);
  void StreamClosed(const std::string& actor_id);
  // Evicts actors unseen for actor_timeout (unless waiting on buffer space);
  // returns how many. Their buffered chunks are dropped and counted.
  int EvictSilent();

  enum class OfferResult { kAccepted, kFull };
  struct OfferOutcome {
    OfferResult result = OfferResult::kAccepted;
    int accepted = 0;
    int stale = 0;
    int duplicate = 0;
    int64_t version = 0;
  };
  // Buffers a validated batch (one without transitions is a heartbeat).
  // INVALID_ARGUMENT for an actor or incarnation that never registered;
  // UNAVAILABLE after Close, or for an evicted or superseded incarnation (it
  // should register again). kFull takes nothing and keeps `on_space`
  // (keyed by `waiter`) to be run once, outside any lock, when space frees
  // or the buffer closes; the caller then offers again.
  absl::StatusOr<OfferOutcome> Offer(const v1::TransitionBatch& batch,
                                     std::vector<ChunkTransition> decoded, const void* waiter,
                                     std::function<void()> on_space);
  // Forgets waiter's pending on_space; true if it was still pending (so it
  // will never run).
  bool CancelWait(const void* waiter);

  // Blocks until an iteration is ready (true, *out filled), the buffer is
  // closed (false) or timeout passes (false).
  bool TakeIteration(absl::Duration timeout, Iteration* out);
  // The learner produced `version`: sync mode accepts chunks of it from now
  // on; async mode drops buffered chunks older than version - max_policy_lag.
  void Advance(int64_t version);
  // Stops accepting chunks and wakes every waiter and TakeIteration.
  void Close();

  int64_t version() const;
  bool closed() const;
  int64_t buffered_chunks() const;
  // Async: the chunks at which an iteration is ready. chunks_per_iteration
  // if set; otherwise about what one sync iteration would hold, so that
  // async makes as many PPO updates per env step as sync. A sync iteration
  // runs each of the actors' envs for steps_per_env steps and then to its
  // episode's end: with L the mean episode length (env steps per ended
  // episode) that is L steps per env when L >= steps_per_env, else about
  // steps_per_env + L / 2. Divided by the mean executed horizon (env steps
  // per chunk), both measured over everything accepted so far, times envs
  // and actors (expected_actors, else those streaming). Until an episode has
  // ended L is taken as steps_per_env; until env steps are known the horizon
  // is taken as 4. 0 in sync mode.
  int64_t AsyncIterationChunks() const;
  BufferCounters counters() const;
  std::vector<ActorInfo> actors() const;

 private:
  struct PerActor {
    ActorInfo info;
    uint64_t last_sequence = 0;           // of this incarnation
    std::vector<ChunkTransition> chunks;  // in arrival order
    bool iteration_ended = false;
    v1::IterationSummary summary;
    absl::Time window_start;  // chunks/s window
    int64_t window_chunks = 0;
    bool streaming = false;  // sent a batch (or heartbeat) since it registered
    int waiting = 0;         // its offers waiting on buffer space
  };
  struct Waiter {
    std::string actor;
    std::function<void()> on_space;
  };

  bool KeepLocked(int64_t policy_version) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void DropActorChunksLocked(PerActor* a) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool ReadyLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool ReadyBeforeDeadlineLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool DeadlinePassedLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool AllEndedLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  int64_t AsyncIterationChunksLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  int EndedLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool LiveLocked(const PerActor& a, absl::Time now) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::vector<std::function<void()>> TakeWaitersLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void ResetCurrentLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const IterationBufferOptions options_;
  mutable absl::Mutex mu_;
  int64_t version_ ABSL_GUARDED_BY(mu_);
  bool taken_ ABSL_GUARDED_BY(mu_) = false;  // sync: the current version's iteration was taken
  absl::Time version_start_ ABSL_GUARDED_BY(mu_);  // when version_ was published
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
  int64_t buffered_ ABSL_GUARDED_BY(mu_) = 0;
  // Async: env steps, ended episodes and chunks over every accepted batch
  // (AsyncIterationChunks).
  int64_t seen_env_steps_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t seen_episodes_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t seen_chunks_ ABSL_GUARDED_BY(mu_) = 0;
  BufferCounters counters_ ABSL_GUARDED_BY(mu_);
  absl::Time window_start_ ABSL_GUARDED_BY(mu_);
  int64_t window_chunks_ ABSL_GUARDED_BY(mu_) = 0;
  std::map<std::string, PerActor> actors_ ABSL_GUARDED_BY(mu_);
  // Evicted actors by id: their batches get UNAVAILABLE; if the same
  // incarnation registers again it keeps its last accepted sequence, so a
  // batch learned before the eviction is still recognised as a re-send.
  struct Evicted {
    uint64_t incarnation = 0;
    uint64_t last_sequence = 0;
  };
  std::map<std::string, Evicted> evicted_ ABSL_GUARDED_BY(mu_);
  // Incarnations replaced by a newer one of the same id: their batches get
  // UNAVAILABLE ("register again"), not INVALID_ARGUMENT.
  std::map<std::string, uint64_t> superseded_ ABSL_GUARDED_BY(mu_);
  std::map<const void*, Waiter> waiters_ ABSL_GUARDED_BY(mu_);
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_ITERATION_BUFFER_H_
