#include "learner/service/learner_service.h"

#include <cstdio>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "common/dehp/train_config.h"
#include "common/dehp/transition_codec.h"
#include "common/log.h"
#include "grpcpp/impl/codegen/proto_utils.h"
#include "learner/service/server_security.h"
#include "proto/grpc_status.h"

namespace dehp::service {
namespace {

// Decodes bytes into msg; false when they are no encoding of its type.
template <typename T>
bool Decode(const grpc::ByteBuffer& bytes, T* msg) {
  grpc::ByteBuffer copy(bytes);  // Deserialize consumes its buffer (shares the slices)
  return grpc::SerializationTraits<T>::Deserialize(&copy, msg).ok();
}

template <typename T>
void Encode(const T& msg, grpc::ByteBuffer* bytes) {
  bool own = false;
  static_cast<void>(grpc::SerializationTraits<T>::Serialize(msg, bytes, &own));
}

grpc::Status Undecodable(const char* type) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                      absl::StrCat("the request is not a valid dehp.v1.", type, " message"));
}

// The reactor of one StreamTransitions call. Exactly one operation (read or
// write) is outstanding at a time, or none while the buffer is full and the
// reactor waits for IterationBuffer's on_space; so every path to Finish is
// taken by a single thread at a time.
class TransitionsReactor : public grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  TransitionsReactor(LearnerService* service, grpc::CallbackServerContext* ctx)
      : service_(service), ctx_(ctx) {
    const absl::Status auth = CheckToken(*ctx, service->options().token);
    if (!auth.ok()) {
      Finish(ToGrpcStatus(auth));
      return;
    }
    StartRead(&in_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {  // the actor closed its side (or the call broke)
      Finish(grpc::Status::OK);
      return;
    }
    batch_.Clear();
    if (!Decode(in_, &batch_)) {
      service_->CountUndecodable();
      Finish(Undecodable("TransitionBatch"));
      return;
    }
    if (actor_id_.empty()) {
      // The stream keeps its actor alive (IterationBuffer::EvictSilent).
      actor_id_ = batch_.actor_id();
      service_->buffer()->StreamOpened(actor_id_);
    } else if (batch_.actor_id() != actor_id_) {
      service_->CountRejected();
      Finish(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                          "one StreamTransitions call carries one actor's batches"));
      return;
    }
    const absl::Status s =
        ValidateBatch(batch_, service_->options().shape, service_->buffer()->version());
    if (!s.ok()) {
      service_->CountRejected();
      Log(LogLevel::kWarning, "dehp-learner: rejected a batch from '%s': %s\n",
          batch_.actor_id().c_str(), std::string(s.message()).c_str());
      Finish(ToGrpcStatus(s));
      return;
    }
    decoded_.clear();
    decoded_.reserve(batch_.transitions_size());
    for (const auto& t : batch_.transitions()) decoded_.push_back(DecodeTransition(t));
    Offer();
  }

  void OnWriteDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "ack could not be written"));
      return;
    }
    StartRead(&in_);
  }

  void OnCancel() override {
    // Waiting for buffer space means no operation would ever complete: end
    // the call here, unless on_space already fired (then Offer finishes it).
    if (service_->buffer()->CancelWait(this)) Finish(grpc::Status::CANCELLED);
  }

  void OnDone() override {
    if (!actor_id_.empty()) service_->buffer()->StreamClosed(actor_id_);
    delete this;
  }

 private:
  // Runs on a gRPC thread, or on the thread that freed buffer space.
  void Offer() {
    absl::StatusOr<IterationBuffer::OfferOutcome> r =
        service_->buffer()->Offer(batch_, decoded_, this, [this] { Offer(); });
    if (!r.ok()) {
      if (absl::IsInvalidArgument(r.status())) service_->CountRejected();
      Finish(ToGrpcStatus(r.status()));
      return;
    }
    if (r->result == IterationBuffer::OfferResult::kFull) {
      if (ctx_->IsCancelled() && service_->buffer()->CancelWait(this)) {
        Finish(grpc::Status::CANCELLED);
      }
      return;  // backpressure: no read until on_space
    }
    ack_.set_sequence(batch_.sequence());
    ack_.set_accepted(r->accepted);
    ack_.set_stale(r->stale);
    ack_.set_duplicate(r->duplicate);
    ack_.set_version(r->version);
    out_.Clear();
    Encode(ack_, &out_);
    StartWrite(&out_);
  }

  LearnerService* service_;
  grpc::CallbackServerContext* ctx_;
  std::string actor_id_;
  grpc::ByteBuffer in_;
  grpc::ByteBuffer out_;
  v1::TransitionBatch batch_;
  std::vector<ChunkTransition> decoded_;
  v1::TransitionAck ack_;
};

// A StreamWeights call refused before it starts (bad token).
class RefusedWeightsWriter : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  explicit RefusedWeightsWriter(const grpc::Status& s) { Finish(s); }
  void OnDone() override { delete this; }
};

}  // namespace

LearnerService::LearnerService(LearnerServiceOptions options, IterationBuffer* buffer,
                               WeightsPublisher* publisher, const StatusSource& learning,
                               EvaluationBoard* evaluations)
    : options_(std::move(options)),
      buffer_(buffer),
      publisher_(publisher),
      learning_(&learning),
      evaluations_(evaluations),
      start_(absl::Now()) {}

void LearnerService::CountRejected() {
  absl::MutexLock lock(&mu_);
  ++rejected_;
}

void LearnerService::CountUndecodable() {
  absl::MutexLock lock(&mu_);
  ++undecodable_;
}

void LearnerService::CountListenerRestart() {
  absl::MutexLock lock(&mu_);
  ++listener_restarts_;
}

template <typename Req, typename Resp, typename Handler>
grpc::ServerUnaryReactor* LearnerService::Unary(grpc::CallbackServerContext* ctx,
                                                const grpc::ByteBuffer* request,
                                                grpc::ByteBuffer* response, Handler handler) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  Req req;
  if (!Decode(*request, &req)) {
    CountUndecodable();
    reactor->Finish(Undecodable(Req::descriptor()->name().c_str()));
    return reactor;
  }
  Resp resp;
  const grpc::Status s = handler(req, &resp);
  if (s.ok()) Encode(resp, response);
  reactor->Finish(s);
  return reactor;
}

grpc::ServerUnaryReactor* LearnerService::Register(grpc::CallbackServerContext* ctx,
                                                   const grpc::ByteBuffer* request,
                                                   grpc::ByteBuffer* response) {
  const absl::Status auth = CheckToken(*ctx, options_.token);
  if (!auth.ok()) {  // before decoding: strangers learn nothing about the payload
    Log(LogLevel::kWarning, "dehp-learner: refused a Register from %s: %s\n", ctx->peer().c_str(),
        std::string(auth.message()).c_str());
    grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
    reactor->Finish(ToGrpcStatus(auth));
    return reactor;
  }
  return Unary<v1::RegisterRequest, v1::RegisterResponse>(
      ctx, request, response,
      [this, ctx](const v1::RegisterRequest& req, v1::RegisterResponse* resp) {
        return DoRegister(ctx, req, resp);
      });
}

grpc::Status LearnerService::DoRegister(grpc::CallbackServerContext* ctx,
                                        const v1::RegisterRequest& request,
                                        v1::RegisterResponse* resp) {
  const v1::RegisterRequest* req = &request;
  const TransitionShape& shape = options_.shape;
  absl::Status s;
  constexpr size_t kMaxActorIdBytes = 128;
  if (req->actor_id().empty()) {
    s = absl::InvalidArgumentError("actor_id must not be empty");
  } else if (req->actor_id().size() > kMaxActorIdBytes) {
    // Not echoed: a huge id would flood the reply and the log.
    s = absl::InvalidArgumentError(
        absl::StrCat("actor_id is ", req->actor_id().size(), " bytes; at most ", kMaxActorIdBytes));
  } else if (!buffer_->CanRegister(req->actor_id())) {
    s = absl::ResourceExhaustedError(
        "the learner has as many registered actors as --max_actors allows");
  } else if (req->task() != options_.task) {
    s = absl::FailedPreconditionError(absl::StrCat("actor '", req->actor_id(), "' runs task '",
                                                   req->task(), "', this learner trains '",
                                                   options_.task, "'"));
  } else if (ChunkShapeOf(*req) != shape) {
    // An actor built before ChunkShape sends the legacy fields; ChunkShapeOf
    // reads them.
    s = absl::FailedPreconditionError(
        CheckSameChunkShape(ChunkShapeOf(*req), absl::StrCat("actor '", req->actor_id(), "'"),
                            shape, "the learner")
            .message());
  } else if (req->base_policy_crc32c() != options_.base_policy_crc32c) {
    // The learner's own CRC only to authenticated callers: it is what a
    // stranger would need to send to pass this check.
    s = absl::FailedPreconditionError(
        options_.client_auth
            ? absl::StrFormat("actor '%s' loaded a different base policy (CRC32C %08x) than the "
                              "learner (%08x): start both with the same --policy file",
                              req->actor_id(), req->base_policy_crc32c(),
                              options_.base_policy_crc32c)
            : absl::StrFormat("actor '%s' loaded a different base policy (CRC32C %08x) than the "
                              "learner: start both with the same --policy file",
                              req->actor_id(), req->base_policy_crc32c()));
  }
  if (s.ok())
    s = buffer_->Register(req->actor_id(), req->incarnation_id(), ctx->peer(), PeerIdentity(*ctx));
  if (s.ok()) {
    *resp->mutable_train_config() = options_.train_config;
    resp->set_version(buffer_->version());
    resp->set_mode(ModeName(options_.train_config.mode()));
    resp->set_gamma(options_.gamma);
    resp->set_learner_incarnation(options_.learner_incarnation);
    resp->set_max_policy_lag(options_.train_config.max_policy_lag());
    resp->set_heartbeat_seconds(options_.heartbeat_seconds);
    v1::LearnerStatus st;
    learning_->FillStatus(&st);
    resp->set_training_done(st.training_done());
    Log(LogLevel::kInfo,
        "dehp-learner: actor '%s' (incarnation %016llx) registered at version %lld\n",
        req->actor_id().c_str(), static_cast<unsigned long long>(req->incarnation_id()),
        static_cast<long long>(resp->version()));
    std::fflush(stdout);
  } else {
    Log(LogLevel::kWarning, "dehp-learner: refused registration: %s\n",
        std::string(s.message()).c_str());
  }
  return ToGrpcStatus(s);
}

grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* LearnerService::StreamTransitions(
    grpc::CallbackServerContext* ctx) {
  return new TransitionsReactor(this, ctx);
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* LearnerService::StreamWeights(
    grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* request) {
  const absl::Status s = CheckToken(*ctx, options_.token);
  if (!s.ok()) return new RefusedWeightsWriter(ToGrpcStatus(s));
  v1::WeightsRequest req;  // its actor_id is informational only
  if (!Decode(*request, &req)) {
    CountUndecodable();
    return new RefusedWeightsWriter(Undecodable("WeightsRequest"));
  }
  // A weights subscriber keeps no actor alive and gates nothing: only
  // transitions (and heartbeats) do.
  return new WeightsWriter(publisher_);
}

grpc::ServerUnaryReactor* LearnerService::GetStatus(grpc::CallbackServerContext* ctx,
                                                    const grpc::ByteBuffer* request,
                                                    grpc::ByteBuffer* response) {
  if (!options_.status_open) {
    const absl::Status s = CheckToken(*ctx, options_.token);
    if (!s.ok()) {
      grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
      reactor->Finish(ToGrpcStatus(s));
      return reactor;
    }
  }
  return Unary<v1::StatusRequest, v1::LearnerStatus>(
      ctx, request, response,
      [this](const v1::StatusRequest&, v1::LearnerStatus* resp) { return DoGetStatus(resp); });
}

grpc::Status LearnerService::DoGetStatus(v1::LearnerStatus* resp) {
  learning_->FillStatus(resp);
  if (evaluations_ != nullptr) evaluations_->FillStatus(resp);
  resp->set_mode(ModeName(options_.train_config.mode()));
  const absl::Time now = absl::Now();
  resp->set_uptime_seconds(absl::ToDoubleSeconds(now - start_));
  const BufferCounters counters = buffer_->counters();
  resp->set_stale_chunks(counters.stale_chunks);
  resp->set_duplicate_chunks(counters.duplicate_chunks);
  resp->set_dropped_incarnation_chunks(counters.dropped_incarnation_chunks);
  resp->set_evicted_actors(counters.evicted_actors);
  resp->set_late_chunks(counters.late_chunks);
  resp->set_deadline_iterations(counters.deadline_iterations);
  resp->set_refused_takeovers(counters.refused_takeovers);
  resp->set_chunks_per_second(counters.chunks_per_second);
  resp->set_buffered_chunks(buffer_->buffered_chunks());
  {
    absl::MutexLock lock(&mu_);
    resp->set_rejected_batches(rejected_);
    resp->set_rejected_requests(undecodable_);
    resp->set_listener_restarts(listener_restarts_);
  }
  for (const ActorInfo& a : buffer_->actors()) {
    v1::ActorStatus* s = resp->add_actors();
    s->set_actor_id(a.id);
    s->set_incarnation_id(a.incarnation);
    s->set_seconds_since_seen(absl::ToDoubleSeconds(now - a.last_seen));
    s->set_chunks(a.chunks);
    s->set_last_version(a.last_version);
    s->set_lag(a.last_version < 0 ? resp->version() : resp->version() - a.last_version);
    s->set_address(a.address);
    s->set_chunks_per_second(a.chunks_per_second);
    s->set_alive(a.alive);
    s->set_dropped_chunks(a.dropped_chunks);
  }
  return grpc::Status::OK;
}

grpc::ServerUnaryReactor* LearnerService::Shutdown(grpc::CallbackServerContext* ctx,
                                                   const grpc::ByteBuffer* request,
                                                   grpc::ByteBuffer* response) {
  const absl::Status s = CheckToken(*ctx, options_.token);
  if (!s.ok()) {
    grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
    reactor->Finish(ToGrpcStatus(s));
    return reactor;
  }
  return Unary<v1::ShutdownRequest, v1::ShutdownResponse>(
      ctx, request, response, [this, ctx](const v1::ShutdownRequest& req, v1::ShutdownResponse*) {
        return DoShutdown(ctx, req);
      });
}

bool LearnerService::MayControl(grpc::CallbackServerContext* ctx) const {
  return options_.client_auth || IsLoopbackPeer(ctx->peer());
}

grpc::Status LearnerService::DoShutdown(grpc::CallbackServerContext* ctx,
                                        const v1::ShutdownRequest& req) {
  if (!MayControl(ctx)) {
    // Without client authentication (a learner started with --insecure, or
    // with server-only TLS) only this machine may stop the run.
    Log(LogLevel::kWarning, "dehp-learner: refused Shutdown from %s (no client authentication)\n",
        ctx->peer().c_str());
    return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                        "Shutdown needs client authentication (a token or mTLS) or a "
                        "caller on the learner's machine");
  }
  Log(LogLevel::kInfo, "dehp-learner: Shutdown requested by %s\n", ctx->peer().c_str());
  std::fflush(stdout);
  options_.request_drain(req.reason().empty() ? "Shutdown RPC" : req.reason());
  return grpc::Status::OK;
}

grpc::ServerUnaryReactor* LearnerService::ReportEvaluation(grpc::CallbackServerContext* ctx,
                                                           const grpc::ByteBuffer* request,
                                                           grpc::ByteBuffer* response) {
  const absl::Status s = CheckToken(*ctx, options_.token);
  if (!s.ok()) {
    grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
    reactor->Finish(ToGrpcStatus(s));
    return reactor;
  }
  return Unary<v1::EvaluationReport, v1::EvaluationAck>(
      ctx, request, response, [this, ctx](const v1::EvaluationReport& req, v1::EvaluationAck*) {
        return DoReportEvaluation(ctx, req);
      });
}

grpc::Status LearnerService::DoReportEvaluation(grpc::CallbackServerContext* ctx,
                                                const v1::EvaluationReport& req) {
  if (evaluations_ == nullptr) {
    return grpc::Status(grpc::StatusCode::UNIMPLEMENTED, "this learner keeps no evaluations");
  }
  if (!MayControl(ctx)) {
    CountRejected();
    return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                        "ReportEvaluation needs client authentication (a token or mTLS) or a "
                        "caller on the learner's machine");
  }
  const std::shared_ptr<const v1::HeadWeights> w = publisher_->latest();
  const absl::Status s = evaluations_->Record(req, w == nullptr ? 0 : w->version());
  if (!s.ok()) {
    CountRejected();
    return ToGrpcStatus(s);
  }
  return grpc::Status::OK;
}

}  // namespace dehp::service
