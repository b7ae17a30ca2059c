#include "learner/service/iteration_buffer.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"

namespace dehp::service {

IterationBuffer::IterationBuffer(const IterationBufferOptions& options, int64_t version)
    : options_(options), version_(version) {}

void IterationBuffer::Register(const std::string& actor_id, uint64_t incarnation) {
  absl::MutexLock lock(&mu_);
  PerActor& a = actors_[actor_id];
  if (a.info.incarnation != incarnation) {
    buffered_ -= static_cast<int64_t>(a.chunks.size());
    a.chunks.clear();
    a.iteration_ended = false;
    a.summary.Clear();
  }
  a.info.id = actor_id;
  a.info.incarnation = incarnation;
  a.info.last_seen = absl::Now();
}

absl::StatusOr<IterationBuffer::OfferOutcome> IterationBuffer::Offer(
    const v1::TransitionBatch& batch, std::vector<ChunkTransition> decoded, const void* waiter,
    std::function<void()> on_space) {
  absl::MutexLock lock(&mu_);
  if (closed_) return absl::UnavailableError("learner is draining");
  auto it = actors_.find(batch.actor_id());
  if (it == actors_.end() || it->second.info.incarnation != batch.incarnation_id()) {
    return absl::InvalidArgumentError(absl::StrCat("unknown actor '", batch.actor_id(),
                                                   "' incarnation ", batch.incarnation_id(),
                                                   ": register first"));
  }
  PerActor& a = it->second;
  a.info.last_seen = absl::Now();
  OfferOutcome out;
  out.version = version_;
  int fresh = 0;
  for (const auto& t : batch.transitions()) fresh += (t.policy_version() == version_ && !taken_);
  // An empty buffer takes any batch, so one batch larger than the bound
  // cannot stall an actor forever.
  if (fresh > 0 && buffered_ > 0 && buffered_ + fresh > options_.max_chunks) {
    waiters_[waiter] = std::move(on_space);
    out.result = OfferResult::kFull;
    return out;
  }
  for (int k = 0; k < batch.transitions_size(); ++k) {
    if (batch.transitions(k).policy_version() == version_ && !taken_) {
      a.chunks.push_back(std::move(decoded[k]));
      ++out.accepted;
    } else {
      ++out.stale;
    }
  }
  buffered_ += out.accepted;
  stale_ += out.stale;
  a.info.chunks += out.accepted;
  if (out.accepted > 0) a.info.last_version = version_;
  if (batch.iteration_end() && batch.iteration_version() == version_ && !taken_) {
    a.iteration_ended = true;
    a.summary = batch.summary();
    a.info.last_version = version_;
  }
  return out;
}

bool IterationBuffer::CancelWait(const void* waiter) {
  absl::MutexLock lock(&mu_);
  return waiters_.erase(waiter) > 0;
}

bool IterationBuffer::ReadyLocked() const {
  if (closed_) return true;
  if (taken_) return false;
  if (options_.chunks_per_iteration > 0 && buffered_ >= options_.chunks_per_iteration) return true;
  if (buffered_ >= options_.max_chunks) return true;
  int ended = 0;
  for (const auto& [id, a] : actors_) ended += a.iteration_ended;
  const int need =
      options_.expected_actors > 0 ? options_.expected_actors : static_cast<int>(actors_.size());
  return need > 0 && ended >= need;
}

std::vector<std::function<void()>> IterationBuffer::TakeWaitersLocked() {
  std::vector<std::function<void()>> w;
  for (auto& [key, f] : waiters_) w.push_back(std::move(f));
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
    if (!mu_.AwaitWithTimeout(absl::Condition(this, &IterationBuffer::ReadyLocked), timeout)) {
      return false;
    }
    if (closed_) return false;
    out->version = version_;
    out->transitions.clear();
    out->summary.Clear();
    out->actors.clear();
    int rank = 0;
    for (auto& [id, a] : actors_) {
      if (a.chunks.empty() && !a.iteration_ended) continue;
      for (ChunkTransition& c : a.chunks) {
        c.env += rank * options_.envs_per_actor;
        out->transitions.push_back(std::move(c));
      }
      out->summary.set_episodes(out->summary.episodes() + a.summary.episodes());
      out->summary.set_successes(out->summary.successes() + a.summary.successes());
      out->summary.set_stage_fraction_sum(out->summary.stage_fraction_sum() +
                                          a.summary.stage_fraction_sum());
      out->summary.set_env_steps(out->summary.env_steps() + a.summary.env_steps());
      out->actors.push_back(id);
      ++rank;
    }
    ResetCurrentLocked();
    taken_ = true;
    wake = TakeWaitersLocked();
  }
  for (auto& f : wake) f();
  return true;
}

void IterationBuffer::Advance(int64_t version) {
  absl::MutexLock lock(&mu_);
  version_ = version;
  taken_ = false;
  ResetCurrentLocked();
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

int64_t IterationBuffer::stale_chunks() const {
  absl::MutexLock lock(&mu_);
  return stale_;
}

int64_t IterationBuffer::buffered_chunks() const {
  absl::MutexLock lock(&mu_);
  return buffered_;
}

std::vector<ActorInfo> IterationBuffer::actors() const {
  absl::MutexLock lock(&mu_);
  std::vector<ActorInfo> out;
  for (const auto& [id, a] : actors_) out.push_back(a.info);
  return out;
}

}  // namespace dehp::service
