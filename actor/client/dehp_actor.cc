#include "actor/client/dehp_actor.h"

#include <malloc.h>

#include <algorithm>
#include <cstdio>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "actor/client/iteration_collector.h"
#include "common/dehp/episode_tally.h"
#include "common/dehp/obs_bounds.h"
#include "common/dehp/train_config.h"
#include "common/diffusion/policy_checkpoint.h"
#include "common/log.h"
#include "common/rng.h"
#include "google/protobuf/util/message_differencer.h"
#include "grpcpp/channel.h"
#include "proto/grpc_status.h"

namespace dehp::actor {

namespace {

// Whether two resolved run configs collect the same way. The learner's
// command line may override how it forms iterations (mode, max_policy_lag,
// chunks_per_iteration), so those are not compared; the actor follows the
// learner's.
bool SameCollection(v1::TrainConfig a, v1::TrainConfig b) {
  for (v1::TrainConfig* c : {&a, &b}) {
    c->clear_mode();
    c->clear_max_policy_lag();
    c->clear_chunks_per_iteration();
  }
  return google::protobuf::util::MessageDifferencer::Equals(a, b);
}

}  // namespace

DehpActor::DehpActor(const DehpActorOptions& options, const Task* task,
                     const diffusion::DiffusionPolicy* policy, ThreadPool* pool,
                     std::shared_ptr<grpc::Channel> channel)
    : options_(options),
      task_(task),
      policy_(policy),
      pool_(pool),
      stub_(v1::Learner::NewStub(channel)),
      outbox_(options.actor_id, options.incarnation) {}

DehpActor::~DehpActor() = default;

absl::Status DehpActor::Run() {
  absl::Duration backoff = options_.initial_backoff;
  absl::Time failing_since = absl::Now();
  // Jitter keeps restarted actors from reconnecting in lock step.
  Rng jitter(options_.incarnation, 7);
  while (true) {
    bool registered = false;
    const absl::Status s = Session(&registered);
    // ALREADY_EXISTS: our id is held by a live registration (a predecessor
    // on a half-open connection, say); it is evicted after the learner's
    // actor timeout, so trying again is right.
    if (s.ok() || !(IsRetryable(s) || absl::IsAlreadyExists(s))) return s;
    if (registered) {
      backoff = options_.initial_backoff;
      failing_since = absl::Now();
    }
    if (absl::Now() - failing_since > options_.give_up_after) {
      return absl::UnavailableError(absl::StrCat("learner unreachable for ",
                                                 absl::FormatDuration(options_.give_up_after), ": ",
                                                 s.message()));
    }
    const absl::Duration wait = backoff * (0.5 + jitter.Uniform());
    Log(LogLevel::kWarning, "dehp-actor %s: %s; reconnecting in %s\n", options_.actor_id.c_str(),
        std::string(s.message()).c_str(), absl::FormatDuration(wait).c_str());
    absl::SleepFor(wait);
    backoff = std::min(backoff * 2, options_.max_backoff);
  }
}

absl::Status DehpActor::Load(const v1::HeadWeights& w) {
  if (w.version() == loaded_version_) return absl::OkStatus();
  absl::Status s = diffusion::ImportTensors(w.head(), head_->parameters(),
                                            absl::StrCat("head weights v", w.version()));
  if (!s.ok()) return s;
  loaded_version_ = w.version();
  return absl::OkStatus();
}

absl::Status DehpActor::Heartbeat(TransitionStream* stream) {
  v1::TransitionBatch beat;
  beat.set_actor_id(options_.actor_id);
  beat.set_incarnation_id(options_.incarnation);
  return stream->SendBatch(beat).status();
}

absl::Status DehpActor::Session(bool* registered) {
  const TaskSpec& spec = task_->spec();
  v1::RegisterRequest req;
  req.set_actor_id(options_.actor_id);
  req.set_incarnation_id(options_.incarnation);
  req.set_task(spec.name);
  *req.mutable_shape() = ToProto(spec);
  req.set_base_policy_crc32c(options_.base_policy_crc32c);
  absl::StatusOr<v1::RegisterResponse> reg =
      Register(stub_.get(), req, absl::Seconds(10), options_.token);
  if (!reg.ok()) return reg.status();
  *registered = true;
  if (reg->training_done()) return absl::OkStatus();
  const v1::TrainConfig& tc = reg->train_config();
  if (options_.expected_config.has_value() && !SameCollection(*options_.expected_config, tc)) {
    return absl::FailedPreconditionError(
        "--config differs from the learner's run config; start both with the same file");
  }
  if (learner_incarnation_ != 0 && reg->learner_incarnation() != learner_incarnation_) {
    // The learner restarted from a checkpoint: whatever it had buffered is
    // gone, so unacked batches are pointless and the current iteration
    // must be collected again.
    outbox_.Clear();
    collected_version_ = -1;
    // It may have resumed from an older version than the head we hold:
    // chunks must carry a version the learner has produced, so the head is
    // reloaded and async envs restart (their open chunks were decided by
    // the newer head).
    loaded_version_ = -1;
    rollout_.reset();
    envs_.reset();
  }
  learner_incarnation_ = reg->learner_incarnation();
  heartbeat_ = reg->heartbeat_seconds() > 0 ? absl::Seconds(reg->heartbeat_seconds())
                                            : options_.default_heartbeat;
  Log(LogLevel::kInfo,
      "dehp-actor %s: registered at version %lld, %s mode (%d envs x %d steps/iteration)\n",
      options_.actor_id.c_str(), static_cast<long long>(reg->version()),
      tc.has_mode() ? ModeName(tc.mode()) : reg->mode().c_str(), tc.envs(), tc.steps_per_env());
  std::fflush(stdout);

  if (head_ == nullptr) {
    absl::StatusOr<std::unique_ptr<ExecutionHorizonHead<float>>> head =
        ExecutionHorizonHead<float>::Create(spec, tc.head());
    if (!head.ok()) return head.status();
    head_ = std::move(*head);
  }
  WeightsSubscription weights(stub_.get(), options_.actor_id, options_.token);
  TransitionStream stream(stub_.get(), options_.token);
  // The first heartbeat opens the stream: from now on the learner counts
  // this actor as one that delivers.
  absl::Status hb = Heartbeat(&stream);
  if (!hb.ok()) return hb;
  if (outbox_.pending() > 0) {
    const size_t n = outbox_.pending();
    absl::Status s = outbox_.Flush(&stream);
    if (!s.ok()) return s;
    Log(LogLevel::kInfo,
        "dehp-actor %s: re-sent %zu unacknowledged batch(es) (%lld duplicate chunks)\n",
        options_.actor_id.c_str(), n, static_cast<long long>(outbox_.duplicate()));
    std::fflush(stdout);
  }
  // The run config's mode; a learner from before it was a config field only
  // named it in RegisterResponse.mode.
  std::string mode = tc.has_mode() ? ModeName(tc.mode()) : reg->mode();
  if (mode == "async") return AsyncLoop(*reg, &weights, &stream);
  if (mode != "sync") {
    return absl::FailedPreconditionError(
        absl::StrCat("the learner runs in mode '", mode, "', which this actor does not know"));
  }
  return SyncLoop(*reg, &weights, &stream);
}

absl::Status DehpActor::SyncLoop(const v1::RegisterResponse& reg, WeightsSubscription* weights,
                                 TransitionStream* stream) {
  const v1::TrainConfig& tc = reg.train_config();
  // After a reconnect to the same learner, the iteration already delivered
  // (or just re-sent) for the current version is not collected again.
  int64_t target = reg.version();
  if (collected_version_ >= target) target = collected_version_ + 1;
  while (true) {
    absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w;
    while (true) {  // heartbeats while the learner learns
      w = weights->Await(target, heartbeat_);
      if (w.ok() || !absl::IsDeadlineExceeded(w.status())) break;
      absl::Status s = Heartbeat(stream);
      if (!s.ok()) return s;
    }
    if (!w.ok()) return w.status();
    const int64_t version = (*w)->version();
    if ((*w)->training_done()) {
      Log(LogLevel::kInfo, "dehp-actor %s: training done at version %lld\n",
          options_.actor_id.c_str(), static_cast<long long>(version));
      return absl::OkStatus();
    }
    absl::Status s = Load(**w);
    if (!s.ok()) return s;
    HeadHorizon horizon(head_.get(), /*greedy=*/false);
    horizon.set_version(version);
    CollectOptions co;
    co.envs = tc.envs();
    co.steps_per_env = tc.steps_per_env();
    co.seed = ActorIterationSeed(tc.seed(), options_.actor_id, version);
    co.gamma = reg.gamma();
    // Collect on a worker thread and heartbeat from this one. If a heartbeat
    // fails the collection still finishes and goes to the outbox, so the
    // reconnected session re-sends it.
    CollectedIteration it;
    absl::Notification collected;
    std::thread worker([&] {
      it = CollectIteration(*task_, *policy_, &horizon, pool_, co);
      collected.Notify();
    });
    absl::Status beat;
    while (beat.ok() && !collected.WaitForNotificationWithTimeout(heartbeat_)) {
      beat = Heartbeat(stream);
    }
    worker.join();
    const v1::IterationSummary summary = it.tally.ToProto();
    outbox_.Add(it.transitions, options_.batch_size, /*iteration_end=*/true, version, summary);
    collected_version_ = version;
    if (!beat.ok()) return beat;
    s = outbox_.Flush(stream);
    if (!s.ok()) return s;
    // The iteration's buffers were freed on worker threads; hand the memory
    // back to the system instead of keeping each arena's high-water mark.
    malloc_trim(0);
    Log(LogLevel::kInfo,
        "dehp-actor %s: sent %zu chunks of version %lld (%lld episodes, %lld successes)\n",
        options_.actor_id.c_str(), it.transitions.size(), static_cast<long long>(version),
        static_cast<long long>(it.tally.episodes), static_cast<long long>(it.tally.successes));
    std::fflush(stdout);
    target = version + 1;
  }
}

absl::Status DehpActor::AsyncLoop(const v1::RegisterResponse& reg, WeightsSubscription* weights,
                                  TransitionStream* stream) {
  const v1::TrainConfig& tc = reg.train_config();
  const TaskSpec& spec = task_->spec();
  if (loaded_version_ < 0) {
    absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w =
        weights->Await(reg.version(), absl::Seconds(30));
    if (!w.ok()) return w.status();
    absl::Status s = Load(**w);
    if (!s.ok()) return s;
  }
  if (envs_ == nullptr) {
    // One stream of episodes per actor id; the version slot -1 is never a
    // sync iteration's.
    const uint64_t seed = ActorIterationSeed(tc.seed(), options_.actor_id, -1);
    envs_ = std::make_unique<BatchedEnvs>(task_, tc.envs(), seed, task_->config().action_noise(),
                                          pool_);
    // an env that blows up ends its episode, rather than send what the learner refuses
    const ObsBounds b =
        SaneObsBounds(policy_->obs_normalizer().min(), policy_->obs_normalizer().max());
    envs_->SetObservationBounds(b.lo, b.hi);
    rollout_ = std::make_unique<Rollout>(envs_.get(), policy_, pool_, seed, reg.gamma());
    rollout_->Reset();
  }
  HeadHorizon horizon(head_.get(), /*greedy=*/false);
  horizon.set_version(loaded_version_);
  std::vector<ChunkTransition> transitions;
  std::vector<EpisodeSummary> episodes;
  EpisodeTally tally(spec.num_stages);  // since the last batch sent
  int64_t sent_chunks = 0;
  absl::Time last_report = absl::Now();
  absl::Time last_sent = absl::Now();
  while (true) {
    // New weights are picked up between decisions; a decision in flight
    // keeps the version (and log-probability) it was made with.
    absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> w = weights->Latest();
    if (!w.ok()) return w.status();
    if (*w != nullptr && (*w)->version() > loaded_version_) {
      if ((*w)->training_done()) {
        Log(LogLevel::kInfo, "dehp-actor %s: training done at version %lld\n",
            options_.actor_id.c_str(), static_cast<long long>((*w)->version()));
        return absl::OkStatus();
      }
      absl::Status s = Load(**w);
      if (!s.ok()) return s;
      horizon.set_version(loaded_version_);
    }
    episodes.clear();
    rollout_->Step(&horizon, &transitions, &episodes);
    tally.env_steps += envs_->size();
    for (const EpisodeSummary& e : episodes) {
      tally.AddEpisode(e.success, e.stages_done, spec.num_stages);
    }
    if (static_cast<int>(transitions.size()) < options_.batch_size) {
      if (absl::Now() - last_sent >= heartbeat_) {
        absl::Status s = Heartbeat(stream);
        if (!s.ok()) return s;
        last_sent = absl::Now();
      }
      continue;
    }
    last_sent = absl::Now();
    outbox_.Add(transitions, options_.batch_size, /*iteration_end=*/false, loaded_version_,
                tally.ToProto());
    sent_chunks += static_cast<int64_t>(transitions.size());
    transitions.clear();
    tally = EpisodeTally(spec.num_stages);
    absl::Status s = outbox_.Flush(stream);
    if (!s.ok()) return s;
    if (absl::Now() - last_report > absl::Seconds(10)) {
      Log(LogLevel::kInfo, "dehp-actor %s: %lld chunks sent, weights v%lld, learner at v%lld\n",
          options_.actor_id.c_str(), static_cast<long long>(sent_chunks),
          static_cast<long long>(loaded_version_),
          static_cast<long long>(outbox_.last_ack_version()));
      std::fflush(stdout);
      last_report = absl::Now();
    }
  }
}

}  // namespace dehp::actor
