#include "actor/client/learner_client.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "grpcpp/grpcpp.h"
#include "proto/grpc_status.h"

namespace dehp::actor {

std::shared_ptr<grpc::Channel> MakeLearnerChannel(const std::string& target, int max_message_mb) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(max_message_mb << 20);
  args.SetMaxSendMessageSize(max_message_mb << 20);
  // gRPC's default reconnect backoff grows to minutes; a restarted learner
  // should be found within about a second.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  return grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(), args);
}

v1::ChunkTransitionProto ToProto(const ChunkTransition& c, int64_t policy_version) {
  v1::ChunkTransitionProto p;
  p.set_env_id(c.env);
  p.set_episode_id(c.episode);
  p.set_chunk_index(c.chunk_index);
  p.set_t_start(c.t_start);
  p.mutable_obs()->Add(c.obs.begin(), c.obs.end());
  p.mutable_chunk()->Add(c.chunk_n.begin(), c.chunk_n.end());
  p.set_h(c.h);
  p.set_executed(c.executed);
  p.set_logp_old(c.logp);
  p.set_reward_disc(c.reward);
  p.set_terminal(c.terminated);
  p.set_truncated(c.truncated);
  p.set_stages_done(c.stages_done);
  p.mutable_next_obs()->Add(c.next_obs.begin(), c.next_obs.end());
  p.set_policy_version(policy_version);
  return p;
}

absl::StatusOr<v1::RegisterResponse> Register(v1::Learner::Stub* stub,
                                              const v1::RegisterRequest& request,
                                              absl::Duration timeout) {
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  v1::RegisterResponse response;
  const absl::Status s = FromGrpcStatus(stub->Register(&ctx, request, &response));
  if (!s.ok()) return s;
  return response;
}

absl::StatusOr<v1::LearnerStatus> GetStatus(v1::Learner::Stub* stub, absl::Duration timeout) {
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  v1::LearnerStatus status;
  const absl::Status s = FromGrpcStatus(stub->GetStatus(&ctx, v1::StatusRequest(), &status));
  if (!s.ok()) return s;
  return status;
}

WeightsSubscription::WeightsSubscription(v1::Learner::Stub* stub, const std::string& actor_id) {
  v1::WeightsRequest request;
  request.set_actor_id(actor_id);
  reader_ = std::thread([this, stub, request] {
    std::unique_ptr<grpc::ClientReader<v1::HeadWeights>> reader =
        stub->StreamWeights(&ctx_, request);
    while (true) {
      auto w = std::make_shared<v1::HeadWeights>();
      if (!reader->Read(w.get())) break;
      absl::MutexLock lock(&mu_);
      latest_ = std::move(w);
    }
    absl::Status s = FromGrpcStatus(reader->Finish());
    // A stream that ends cleanly still means "reconnect": weights stop
    // only when the learner goes away.
    if (s.ok()) s = absl::UnavailableError("weights stream ended");
    absl::MutexLock lock(&mu_);
    ended_ = true;
    end_status_ = s;
  });
}

WeightsSubscription::~WeightsSubscription() {
  ctx_.TryCancel();
  reader_.join();
}

bool WeightsSubscription::ReadyLocked() const {
  return ended_ || (latest_ != nullptr && latest_->version() >= min_version_);
}

absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> WeightsSubscription::Await(
    int64_t min_version, absl::Duration timeout) {
  absl::MutexLock lock(&mu_);
  min_version_ = min_version;
  mu_.AwaitWithTimeout(absl::Condition(this, &WeightsSubscription::ReadyLocked), timeout);
  // Weights that arrived are good even if the call has ended since.
  if (latest_ != nullptr && latest_->version() >= min_version) return latest_;
  if (ended_) return end_status_;
  return absl::DeadlineExceededError(
      absl::StrCat("no head weights of version ", min_version, " yet"));
}

TransitionStream::TransitionStream(v1::Learner::Stub* stub, std::string actor_id,
                                   uint64_t incarnation)
    : actor_id_(std::move(actor_id)), incarnation_(incarnation) {
  stream_ = stub->StreamTransitions(&ctx_);
}

TransitionStream::~TransitionStream() {
  if (!broken_) {
    stream_->WritesDone();
    v1::TransitionAck ack;
    while (stream_->Read(&ack)) {
    }
    stream_->Finish().ok();
  }
}

absl::Status TransitionStream::FinishWithError() {
  broken_ = true;
  const absl::Status s = FromGrpcStatus(stream_->Finish());
  if (!s.ok()) return s;
  return absl::UnavailableError("transition stream closed by the learner");
}

absl::StatusOr<v1::TransitionAck> TransitionStream::SendBatch(v1::TransitionBatch batch) {
  if (broken_) return absl::FailedPreconditionError("transition stream already failed");
  batch.set_sequence(++sequence_);
  v1::TransitionAck ack;
  if (!stream_->Write(batch) || !stream_->Read(&ack)) return FinishWithError();
  if (ack.sequence() != batch.sequence()) {
    return absl::InternalError(
        absl::StrCat("ack for batch ", ack.sequence(), ", expected ", batch.sequence()));
  }
  return ack;
}

absl::Status TransitionStream::SendIteration(const std::vector<ChunkTransition>& transitions,
                                             int64_t version, const v1::IterationSummary& summary,
                                             int batch_size) {
  size_t next = 0;
  do {
    v1::TransitionBatch batch;
    batch.set_actor_id(actor_id_);
    batch.set_incarnation_id(incarnation_);
    const size_t end = std::min(transitions.size(), next + static_cast<size_t>(batch_size));
    for (; next < end; ++next) *batch.add_transitions() = ToProto(transitions[next], version);
    if (next == transitions.size()) {
      batch.set_iteration_end(true);
      batch.set_iteration_version(version);
      *batch.mutable_summary() = summary;
    }
    absl::StatusOr<v1::TransitionAck> ack = SendBatch(std::move(batch));
    if (!ack.ok()) return ack.status();
  } while (next < transitions.size());
  return absl::OkStatus();
}

}  // namespace dehp::actor
