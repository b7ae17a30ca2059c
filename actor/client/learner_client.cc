#include "actor/client/learner_client.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "common/dehp/transition_codec.h"
#include "common/file_io.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/security/credentials.h"
#include "proto/grpc_status.h"

namespace dehp::actor {
namespace {

grpc::ChannelArguments LearnerChannelArguments(int max_message_mb) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(max_message_mb << 20);
  args.SetMaxSendMessageSize(max_message_mb << 20);
  // gRPC's default reconnect backoff grows to minutes; a restarted learner
  // should be found within about a second.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  // Keepalive agreed with dehp-learner (--keepalive_s 20): a silent sync
  // actor's connection stays up, and a dead learner is noticed in ~40 s.
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 30 * 1000);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10 * 1000);
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  return args;
}

absl::StatusOr<std::string> ReadNamed(const std::string& path, const char* flag) {
  absl::StatusOr<std::string> s = ReadFile(path);
  if (!s.ok())
    return absl::Status(s.status().code(), absl::StrCat(flag, ": ", s.status().message()));
  return s;
}

}  // namespace

std::shared_ptr<grpc::Channel> MakeLearnerChannel(const std::string& target, int max_message_mb) {
  return grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(),
                                   LearnerChannelArguments(max_message_mb));
}

absl::StatusOr<LearnerConnection> ConnectLearner(const std::string& target, int max_message_mb,
                                                 const ClientSecurityOptions& o) {
  LearnerConnection c;
  if (!o.token_file.empty()) {
    absl::StatusOr<std::string> t = ReadNamed(o.token_file, "--token_file");
    if (!t.ok()) return t.status();
    c.token = std::string(absl::StripAsciiWhitespace(*t));
    if (c.token.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("--token_file '", o.token_file, "' is empty"));
    }
  }
  const bool client_cert = !o.tls_cert_file.empty() || !o.tls_key_file.empty();
  if (client_cert && (o.tls_cert_file.empty() || o.tls_key_file.empty())) {
    return absl::InvalidArgumentError("a client certificate needs both --tls_cert and --tls_key");
  }
  if (client_cert && o.tls_ca_file.empty()) {
    return absl::InvalidArgumentError("--tls_cert/--tls_key need --tls_ca (the learner's CA)");
  }
  grpc::ChannelArguments args = LearnerChannelArguments(max_message_mb);
  if (o.tls_ca_file.empty()) {
    c.channel = grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(), args);
    return c;
  }
  grpc::SslCredentialsOptions ssl;
  absl::StatusOr<std::string> ca = ReadNamed(o.tls_ca_file, "--tls_ca");
  if (!ca.ok()) return ca.status();
  ssl.pem_root_certs = *ca;
  if (client_cert) {
    absl::StatusOr<std::string> cert = ReadNamed(o.tls_cert_file, "--tls_cert");
    if (!cert.ok()) return cert.status();
    absl::StatusOr<std::string> key = ReadNamed(o.tls_key_file, "--tls_key");
    if (!key.ok()) return key.status();
    ssl.pem_cert_chain = *cert;
    ssl.pem_private_key = *key;
  }
  if (!o.tls_server_name.empty()) {
    args.SetSslTargetNameOverride(o.tls_server_name);
  }
  c.channel = grpc::CreateCustomChannel(target, grpc::SslCredentials(ssl), args);
  return c;
}

void AddToken(grpc::ClientContext* ctx, const std::string& token) {
  if (!token.empty()) ctx->AddMetadata("authorization", absl::StrCat("Bearer ", token));
}

absl::StatusOr<v1::RegisterResponse> Register(v1::Learner::Stub* stub,
                                              const v1::RegisterRequest& request,
                                              absl::Duration timeout, const std::string& token) {
  grpc::ClientContext ctx;
  AddToken(&ctx, token);
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  v1::RegisterResponse response;
  const absl::Status s = FromGrpcStatus(stub->Register(&ctx, request, &response));
  if (!s.ok()) return s;
  return response;
}

absl::StatusOr<v1::LearnerStatus> GetStatus(v1::Learner::Stub* stub, absl::Duration timeout,
                                            const std::string& token) {
  grpc::ClientContext ctx;
  AddToken(&ctx, token);
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  v1::LearnerStatus status;
  const absl::Status s = FromGrpcStatus(stub->GetStatus(&ctx, v1::StatusRequest(), &status));
  if (!s.ok()) return s;
  return status;
}

absl::Status Shutdown(v1::Learner::Stub* stub, const std::string& reason, absl::Duration timeout,
                      const std::string& token) {
  grpc::ClientContext ctx;
  AddToken(&ctx, token);
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  v1::ShutdownRequest request;
  request.set_reason(reason);
  v1::ShutdownResponse response;
  return FromGrpcStatus(stub->Shutdown(&ctx, request, &response));
}

absl::Status ReportEvaluation(v1::Learner::Stub* stub, const v1::EvaluationReport& report,
                              absl::Duration timeout, const std::string& token) {
  grpc::ClientContext ctx;
  AddToken(&ctx, token);
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  v1::EvaluationAck ack;
  return FromGrpcStatus(stub->ReportEvaluation(&ctx, report, &ack));
}

WeightsSubscription::WeightsSubscription(v1::Learner::Stub* stub, const std::string& actor_id,
                                         const std::string& token) {
  AddToken(&ctx_, token);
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

absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> WeightsSubscription::Latest() {
  absl::MutexLock lock(&mu_);
  if (ended_) return end_status_;
  return latest_;
}

TransitionStream::TransitionStream(v1::Learner::Stub* stub, const std::string& token) {
  AddToken(&ctx_, token);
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

absl::StatusOr<v1::TransitionAck> TransitionStream::SendBatch(const v1::TransitionBatch& batch) {
  if (broken_) return absl::FailedPreconditionError("transition stream already failed");
  v1::TransitionAck ack;
  if (!stream_->Write(batch) || !stream_->Read(&ack)) return FinishWithError();
  if (ack.sequence() != batch.sequence()) {
    return absl::InternalError(
        absl::StrCat("ack for batch ", ack.sequence(), ", expected ", batch.sequence()));
  }
  return ack;
}

Outbox::Outbox(std::string actor_id, uint64_t incarnation)
    : actor_id_(std::move(actor_id)), incarnation_(incarnation) {}

void Outbox::Add(const std::vector<ChunkTransition>& transitions, int batch_size,
                 bool iteration_end, int64_t version, const v1::IterationSummary& summary) {
  size_t next = 0;
  do {
    Pending p;
    v1::TransitionBatch& batch = p.batch;
    batch.set_actor_id(actor_id_);
    batch.set_incarnation_id(incarnation_);
    batch.set_sequence(++sequence_);
    const size_t end = std::min(transitions.size(), next + static_cast<size_t>(batch_size));
    for (; next < end; ++next) {
      *batch.add_transitions() = EncodeTransition(transitions[next]);
    }
    if (next == transitions.size()) {
      if (iteration_end) {
        batch.set_iteration_end(true);
        batch.set_iteration_version(version);
      }
      *batch.mutable_summary() = summary;
    }
    pending_.push_back(std::move(p));
  } while (next < transitions.size());
}

absl::Status Outbox::Flush(TransitionStream* stream) {
  size_t done = 0;
  absl::Status status;
  for (; done < pending_.size(); ++done) {
    Pending& p = pending_[done];
    if (p.sent) ++resent_;
    p.sent = true;
    absl::StatusOr<v1::TransitionAck> ack = stream->SendBatch(p.batch);
    if (!ack.ok()) {
      status = ack.status();
      break;
    }
    accepted_ += ack->accepted();
    stale_ += ack->stale();
    duplicate_ += ack->duplicate();
    last_ack_version_ = ack->version();
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(done));
  return status;
}

}  // namespace dehp::actor
