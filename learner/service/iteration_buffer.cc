#include "learner/service/iteration_buffer.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/dehp/episode_tally.h"

namespace dehp::service {
namespace {

constexpr absl::Duration kRateWindow = absl::Seconds(10);

void AddSummary(const v1::IterationSummary& s, v1::IterationSummary* sum) {
  EpisodeTally t = EpisodeTally::FromProto(*sum);
  t.Merge(EpisodeTally::FromProto(s));
  *sum = t.ToProto();
}

// Chunks per second over a window that restarts every kRateWindow; `rate`
// keeps the last full window's figure, the running window is used until
// the first one completes.
void UpdateRate(absl::Time now, int64_t added, absl::Time* start, int64_t* count, double* rate,
                bool* have_rate) {
  *count += added;
  const double dt = absl::ToDoubleSeconds(now - *start);
  if (now - *start >= kRateWindow) {
    *rate = static_cast<double>(*count) / dt;
    *have_rate = true;
    *start = now;
    *count = 0;
  } else if (!*have_rate && dt > 0.5) {
    *rate = static_cast<double>(*count) / dt;
  }
}

}  // namespace

IterationBuffer::IterationBuffer(const IterationBufferOptions& options, int64_t version)
    : options_(options),
      version_(version),
      version_start_(absl::Now()),
      window_start_(absl::Now()) {}

bool IterationBuffer::LiveLocked(const PerActor& a, absl::Time now) const {
  return a.waiting > 0 || now - a.info.last_seen <= options_.actor_timeout;
}

bool IterationBuffer::CanRegister(const std::string& actor_id) const {
  absl::MutexLock lock(&mu_);
  return options_.max_actors <= 0 || actors_.count(actor_id) > 0 ||
         static_cast<int>(actors_.size()) < options_.max_actors;
}

absl::Status IterationBuffer::Register(const std::string& actor_id, uint64_t incarnation,
                                       const std::string& address, const std::string& identity) {
  absl::MutexLock lock(&mu_);
  const absl::Time now = absl::Now();
  auto existing = actors_.find(actor_id);
  if (existing != actors_.end() && existing->second.info.incarnation != incarnation) {
    const PerActor& old = existing->second;
    // A crashed actor's stream is closed at once, so its restart takes over
    // immediately; a live one (stream open, heard from lately) keeps its id.
    const bool live = old.info.open_streams > 0 && LiveLocked(old, now);
    const bool same_identity_newer =
        !identity.empty() && identity == old.info.identity && incarnation > old.info.incarnation;
    if (live && !same_identity_newer) {
      ++counters_.refused_takeovers;
      return absl::AlreadyExistsError(absl::StrCat(
          "actor id '", actor_id, "' is registered by a live actor (another incarnation, seen ",
          absl::FormatDuration(absl::Trunc(now - old.info.last_seen, absl::Milliseconds(1))),
          " ago); use another --actor_id, or retry after it stops (evicted after ",
          absl::FormatDuration(options_.actor_timeout), " of silence)"));
    }
    superseded_[actor_id] = old.info.incarnation;
  }
  const bool known = existing != actors_.end();
  PerActor& a = actors_[actor_id];
  if (!known) {
    a.window_start = absl::Now();
    auto ev = evicted_.find(actor_id);
    if (ev != evicted_.end() && ev->second.incarnation == incarnation) {
      a.last_sequence = ev->second.last_sequence;
    }
  } else if (a.info.incarnation != incarnation) {
    DropActorChunksLocked(&a);
    a.iteration_ended = false;
    a.summary.Clear();
    a.last_sequence = 0;
    a.streaming = false;
  }
  evicted_.erase(actor_id);
  auto sup = superseded_.find(actor_id);
  if (sup != superseded_.end() && sup->second == incarnation) superseded_.erase(sup);
  a.info.id = actor_id;
  a.info.incarnation = incarnation;
  a.info.identity = identity;
  if (!address.empty()) a.info.address = address;
  a.info.last_seen = now;
  a.info.alive = true;
  return absl::OkStatus();
}

void IterationBuffer::StreamOpened(const std::string& actor_id) {
  absl::MutexLock lock(&mu_);
  auto it = actors_.find(actor_id);
  if (it == actors_.end()) return;
  ++it->second.info.open_streams;
  it->second.info.last_seen = absl::Now();
}

void IterationBuffer::StreamClosed(const std::string& actor_id) {
  absl::MutexLock lock(&mu_);
  auto it = actors_.find(actor_id);
  if (it == actors_.end()) return;
  it->second.info.open_streams = std::max(0, it->second.info.open_streams - 1);
  it->second.info.last_seen = absl::Now();
}

void IterationBuffer::DropActorChunksLocked(PerActor* a) {
  const auto n = static_cast<int64_t>(a->chunks.size());
  buffered_ -= n;
  counters_.dropped_incarnation_chunks += n;
  a->info.dropped_chunks += n;
  a->chunks.clear();
}

int IterationBuffer::EvictSilent() {
  std::vector<std::function<void()>> wake;
  int evicted = 0;
  {
    absl::MutexLock lock(&mu_);
    const absl::Time now = absl::Now();
    for (auto it = actors_.begin(); it != actors_.end();) {
      PerActor& a = it->second;
      if (LiveLocked(a, now)) {
        ++it;
        continue;
      }
      DropActorChunksLocked(&a);
      evicted_[it->first] = {a.info.incarnation, a.last_sequence};
      ++counters_.evicted_actors;
      ++evicted;
      it = actors_.erase(it);
    }
    if (evicted > 0) wake = TakeWaitersLocked();
  }
  for (auto& f : wake) f();
  return evicted;
}

bool IterationBuffer::KeepLocked(int64_t policy_version) const {
  if (options_.async) {
    return policy_version <= version_ && policy_version >= version_ - options_.max_policy_lag;
  }
  return policy_version == version_ && !taken_;
}

absl::StatusOr<IterationBuffer::OfferOutcome> IterationBuffer::Offer(
    const v1::TransitionBatch& batch, std::vector<ChunkTransition> decoded, const void* waiter,
    std::function<void()> on_space) {
  absl::MutexLock lock(&mu_);
  if (closed_) return absl::UnavailableError("learner is draining");
  auto it = actors_.find(batch.actor_id());
  if (it == actors_.end() || it->second.info.incarnation != batch.incarnation_id()) {
    auto sup = superseded_.find(batch.actor_id());
    if (sup != superseded_.end() && sup->second == batch.incarnation_id()) {
      return absl::UnavailableError(
          absl::StrCat("actor '", batch.actor_id(),
                       "': this incarnation's registration was superseded by a newer one of the "
                       "same id: register again"));
    }
    auto ev = evicted_.find(batch.actor_id());
    if (ev != evicted_.end() && ev->second.incarnation == batch.incarnation_id()) {
      return absl::UnavailableError(absl::StrCat(
          "actor '", batch.actor_id(), "' was evicted after ",
          absl::FormatDuration(options_.actor_timeout), " of silence: register again"));
    }
    return absl::InvalidArgumentError(
        absl::StrCat("unknown actor '", batch.actor_id().substr(0, 128), "' incarnation ",
                     batch.incarnation_id(), ": register first"));
  }
  PerActor& a = it->second;
  const absl::Time now = absl::Now();
  a.info.last_seen = now;
  a.streaming = true;
  OfferOutcome out;
  out.version = version_;
  // Sequence 0 means "not sequenced" (no re-send detection).
  if (batch.sequence() != 0 && batch.sequence() <= a.last_sequence) {
    out.duplicate = batch.transitions_size();
    counters_.duplicate_chunks += out.duplicate;
    return out;
  }
  int fresh = 0;
  for (const auto& t : batch.transitions()) fresh += KeepLocked(t.policy_version());
  // An empty buffer takes any batch, so one batch larger than the bound
  // cannot stall an actor forever.
  const int64_t per_actor = options_.max_chunks_per_actor;
  const auto mine = static_cast<int64_t>(a.chunks.size());
  if (fresh > 0 && ((buffered_ > 0 && buffered_ + fresh > options_.max_chunks) ||
                    (per_actor > 0 && mine > 0 && mine + fresh > per_actor))) {
    auto old = waiters_.find(waiter);
    if (old != waiters_.end()) {
      auto w = actors_.find(old->second.actor);
      if (w != actors_.end()) --w->second.waiting;
    }
    waiters_[waiter] = Waiter{batch.actor_id(), std::move(on_space)};
    ++a.waiting;
    out.result = OfferResult::kFull;
    return out;
  }
  for (int k = 0; k < batch.transitions_size(); ++k) {
    const int64_t v = batch.transitions(k).policy_version();
    if (KeepLocked(v)) {
      decoded[k].policy_version = v;
      a.chunks.push_back(std::move(decoded[k]));
      ++out.accepted;
      a.info.last_version = std::max(a.info.last_version, v);
    } else {
      ++out.stale;
    }
  }
  if (batch.sequence() != 0) a.last_sequence = batch.sequence();
  buffered_ += out.accepted;
  counters_.stale_chunks += out.stale;
  counters_.accepted_chunks += out.accepted;
  a.info.chunks += out.accepted;
  bool have = a.info.chunks_per_second > 0;
  UpdateRate(now, out.accepted, &a.window_start, &a.window_chunks, &a.info.chunks_per_second,
             &have);
  bool have_total = counters_.chunks_per_second > 0;
  UpdateRate(now, out.accepted, &window_start_, &window_chunks_, &counters_.chunks_per_second,
             &have_total);
  if (options_.async) {
    AddSummary(batch.summary(), &a.summary);
    // A peer's counts are bounded by what its chunks can hold, so a hostile
    // one can neither overflow the estimate nor shrink iterations to nothing:
    // each env ends at most one episode per chunk it sends (plus one in
    // flight), and a chunk runs at most kMaxHorizon env steps.
    constexpr int64_t kMaxHorizon = 256;  // ChunkShape's bound on H
    const int64_t bound = out.accepted + std::max(1, options_.envs_per_actor);
    seen_env_steps_ += std::clamp<int64_t>(batch.summary().env_steps(), 0, kMaxHorizon * bound);
    seen_episodes_ += std::clamp<int64_t>(batch.summary().episodes(), 0, bound);
    seen_chunks_ += out.accepted;
  } else if (batch.iteration_end() && batch.iteration_version() == version_ && !taken_) {
    a.iteration_ended = true;
    a.summary = batch.summary();
    a.info.last_version = version_;
  }
  return out;
}

bool IterationBuffer::CancelWait(const void* waiter) {
  absl::MutexLock lock(&mu_);
  auto it = waiters_.find(waiter);
  if (it == waiters_.end()) return false;
  auto a = actors_.find(it->second.actor);
  if (a != actors_.end()) --a->second.waiting;
  waiters_.erase(it);
  return true;
}

int IterationBuffer::EndedLocked() const {
  int ended = 0;
  for (const auto& [id, a] : actors_) ended += a.iteration_ended;
  return ended;
}

bool IterationBuffer::AllEndedLocked() const {
  int ended = 0;
  int streaming = 0;
  for (const auto& [id, a] : actors_) {
    ended += a.iteration_ended;
    streaming += a.streaming || a.iteration_ended;
  }
  const int need = options_.expected_actors > 0 ? options_.expected_actors : streaming;
  if (need > 0 && ended >= need) return true;
  // An actor was evicted and has not come back: the ones that are still
  // here need not wait for it.
  return !evicted_.empty() && ended > 0 && ended >= streaming;
}

bool IterationBuffer::ReadyLocked() const {
  if (closed_) return true;
  if (taken_) return false;
  return ReadyBeforeDeadlineLocked() || (!options_.async && DeadlinePassedLocked());
}

int64_t IterationBuffer::AsyncIterationChunks() const {
  absl::MutexLock lock(&mu_);
  return AsyncIterationChunksLocked();
}

int64_t IterationBuffer::AsyncIterationChunksLocked() const {
  if (!options_.async) return 0;
  if (options_.chunks_per_iteration > 0) return options_.chunks_per_iteration;
  int actors = options_.expected_actors;
  if (actors <= 0) {
    for (const auto& [id, a] : actors_) actors += a.streaming;
  }
  const double spe = std::max(1, options_.steps_per_env);
  double steps = spe;  // per env
  if (seen_episodes_ > 0) {
    const double length = static_cast<double>(seen_env_steps_) / seen_episodes_;
    steps = length >= spe ? length : spe + length / 2;
  }
  const double h = seen_chunks_ > 0 && seen_env_steps_ > 0
                       ? static_cast<double>(seen_env_steps_) / seen_chunks_
                       : 4.0;
  const double chunks = std::max(1, actors) * std::max(1, options_.envs_per_actor) * steps / h;
  // At most what the buffer holds (an offer the buffer cannot take also
  // makes an async iteration ready: ReadyBeforeDeadlineLocked).
  const double cap = static_cast<double>(std::max<int64_t>(1, options_.max_chunks));
  return static_cast<int64_t>(std::clamp(std::ceil(chunks), 1.0, cap));
}

bool IterationBuffer::ReadyBeforeDeadlineLocked() const {
  if (options_.chunks_per_iteration > 0 && buffered_ >= options_.chunks_per_iteration) return true;
  if (options_.async && options_.chunks_per_iteration <= 0 &&
      buffered_ >= AsyncIterationChunksLocked()) {
    return true;
  }
  if (buffered_ >= options_.max_chunks) return true;
  // Async: an actor whose batch the buffer cannot take would otherwise wait
  // for ever below the iteration size; learn from what is there.
  if (options_.async && buffered_ > 0 && !waiters_.empty()) return true;
  if (options_.max_chunks_per_actor > 0) {
    for (const auto& [id, a] : actors_) {
      if (static_cast<int64_t>(a.chunks.size()) >= options_.max_chunks_per_actor) return true;
    }
  }
  return !options_.async && AllEndedLocked();
}

bool IterationBuffer::DeadlinePassedLocked() const {
  // absl::Now() is re-read each time TakeIteration's wait, which is bounded
  // by the deadline, wakes up.
  return options_.iteration_timeout > absl::ZeroDuration() &&
         absl::Now() - version_start_ >= options_.iteration_timeout && EndedLocked() > 0;
}

std::vector<std::function<void()>> IterationBuffer::TakeWaitersLocked() {
  std::vector<std::function<void()>> w;
  for (auto& [key, waiter] : waiters_) {
    auto a = actors_.find(waiter.actor);
    if (a != actors_.end()) --a->second.waiting;
    w.push_back(std::move(waiter.on_space));
  }
  waiters_.clear();
  return w;
}

void IterationBuffer::ResetCurrentLocked() {
  for (auto& [id, a] : actors_) {
    a.chunks.clear();
    a.iteration_ended = false;
    a.summary.Clear();
  }
  buffered_ = 0;
}

bool IterationBuffer::TakeIteration(absl::Duration timeout, Iteration* out) {
  std::vector<std::function<void()>> wake;
  {
    absl::MutexLock lock(&mu_);
    // Wake at the deadline too: the condition reads the clock but nothing
    // else would re-evaluate it then.
    const absl::Time give_up = absl::Now() + timeout;
    bool ready = false;
    while (!ready) {
      absl::Duration wait = give_up - absl::Now();
      if (wait <= absl::ZeroDuration()) break;
      if (!options_.async && options_.iteration_timeout > absl::ZeroDuration()) {
        const absl::Duration to_deadline =
            version_start_ + options_.iteration_timeout - absl::Now() + absl::Milliseconds(1);
        if (to_deadline > absl::ZeroDuration()) wait = std::min(wait, to_deadline);
      }
      ready = mu_.AwaitWithTimeout(absl::Condition(this, &IterationBuffer::ReadyLocked), wait);
    }
    if (!ready || closed_) return false;
    out->version = version_;
    out->transitions.clear();
    out->summary.Clear();
    out->actors.clear();
    out->late_actors.clear();
    // Sync: taken before every actor ended, i.e. at the deadline. The
    // actors that had not ended are late; their chunks are dropped.
    const bool at_deadline = !options_.async && !ReadyBeforeDeadlineLocked();
    if (at_deadline) ++counters_.deadline_iterations;
    int rank = 0;
    for (auto& [id, a] : actors_) {
      if (at_deadline && !a.iteration_ended) {
        if (!a.chunks.empty() || a.streaming) out->late_actors.push_back(id);
        counters_.late_chunks += static_cast<int64_t>(a.chunks.size());
        continue;
      }
      if (a.chunks.empty() && !a.iteration_ended && a.summary.episodes() == 0) continue;
      for (ChunkTransition& c : a.chunks) {
        c.env += rank * options_.envs_per_actor;
        out->transitions.push_back(std::move(c));
      }
      AddSummary(a.summary, &out->summary);
      out->actors.push_back(id);
      ++rank;
    }
    ResetCurrentLocked();
    // Async mode keeps accepting chunks of the current version while it is
    // being learned from.
    taken_ = !options_.async;
    wake = TakeWaitersLocked();
  }
  for (auto& f : wake) f();
  return true;
}

void IterationBuffer::Advance(int64_t version) {
  absl::MutexLock lock(&mu_);
  version_ = version;
  version_start_ = absl::Now();
  taken_ = false;
  if (!options_.async) {
    ResetCurrentLocked();
    return;
  }
  const int64_t oldest = version - options_.max_policy_lag;
  for (auto& [id, a] : actors_) {
    const auto before = static_cast<int64_t>(a.chunks.size());
    a.chunks.erase(
        std::remove_if(a.chunks.begin(), a.chunks.end(),
                       [oldest](const ChunkTransition& c) { return c.policy_version < oldest; }),
        a.chunks.end());
    const int64_t dropped = before - static_cast<int64_t>(a.chunks.size());
    buffered_ -= dropped;
    counters_.stale_chunks += dropped;
  }
}

void IterationBuffer::Close() {
  std::vector<std::function<void()>> wake;
  {
    absl::MutexLock lock(&mu_);
    closed_ = true;
    wake = TakeWaitersLocked();
  }
  for (auto& f : wake) f();
}

int64_t IterationBuffer::version() const {
  absl::MutexLock lock(&mu_);
  return version_;
}

bool IterationBuffer::closed() const {
  absl::MutexLock lock(&mu_);
  return closed_;
}

int64_t IterationBuffer::buffered_chunks() const {
  absl::MutexLock lock(&mu_);
  return buffered_;
}

BufferCounters IterationBuffer::counters() const {
  absl::MutexLock lock(&mu_);
  BufferCounters c = counters_;
  // A figure from a window that ended long ago says nothing about now.
  if (absl::Now() - window_start_ > 2 * kRateWindow) c.chunks_per_second = 0.0;
  return c;
}

std::vector<ActorInfo> IterationBuffer::actors() const {
  absl::MutexLock lock(&mu_);
  std::vector<ActorInfo> out;
  const absl::Time now = absl::Now();
  for (const auto& [id, a] : actors_) {
    ActorInfo info = a.info;
    if (now - a.window_start > 2 * kRateWindow) info.chunks_per_second = 0.0;
    info.alive = LiveLocked(a, now);
    out.push_back(info);
  }
  return out;
}

}  // namespace dehp::service
