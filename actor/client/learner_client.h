// The actor's side of dehp.v1.Learner: one channel and stub per process,
// reused across reconnects. Every call returns an absl::Status converted
// from gRPC's in one place (proto/grpc_status.h); IsRetryable() tells the
// caller whether reconnecting can help.
#ifndef DEHP_ACTOR_CLIENT_LEARNER_CLIENT_H_
#define DEHP_ACTOR_CLIENT_LEARNER_CLIENT_H_

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/dehp/chunk_transition.h"
#include "dehp/v1/service.grpc.pb.h"
#include "grpcpp/channel.h"

namespace dehp::actor {

// A plaintext channel to target ("host:port") with short reconnect backoff
// (the actor's own backoff decides how often to retry), message limits and
// keepalive pings every 30 s (the learner accepts them every 20 s or more).
std::shared_ptr<grpc::Channel> MakeLearnerChannel(const std::string& target, int max_message_mb);

// How to reach a learner that wants TLS and/or a token.
struct ClientSecurityOptions {
  std::string tls_ca_file;      // PEM CA that signed the learner's certificate (enables TLS)
  std::string tls_cert_file;    // PEM client certificate (mTLS)
  std::string tls_key_file;     // its private key
  std::string tls_server_name;  // expected name in the learner's certificate (default: host)
  std::string token_file;       // shared bearer token
};

// A channel plus the token every call adds (see AddToken).
struct LearnerConnection {
  std::shared_ptr<grpc::Channel> channel;
  std::string token;
};

absl::StatusOr<LearnerConnection> ConnectLearner(const std::string& target, int max_message_mb,
                                                 const ClientSecurityOptions& security);

// Adds "authorization: Bearer <token>" unless token is empty.
void AddToken(grpc::ClientContext* ctx, const std::string& token);

// Fail-fast unary calls: a learner that is down gives UNAVAILABLE at once.
absl::StatusOr<v1::RegisterResponse> Register(v1::Learner::Stub* stub,
                                              const v1::RegisterRequest& request,
                                              absl::Duration timeout,
                                              const std::string& token = "");
absl::StatusOr<v1::LearnerStatus> GetStatus(v1::Learner::Stub* stub, absl::Duration timeout,
                                            const std::string& token = "");
absl::Status Shutdown(v1::Learner::Stub* stub, const std::string& reason, absl::Duration timeout,
                      const std::string& token = "");

absl::Status ReportEvaluation(v1::Learner::Stub* stub, const v1::EvaluationReport& report,
                              absl::Duration timeout, const std::string& token = "");

// A StreamWeights call read by its own thread; the newest weights are kept.
class WeightsSubscription {
 public:
  WeightsSubscription(v1::Learner::Stub* stub, const std::string& actor_id,
                      const std::string& token = "");
  // Cancels the call and joins the reader.
  ~WeightsSubscription();

  // Blocks until weights of version >= min_version have arrived (returns the
  // newest), the call ended (its status; UNAVAILABLE if it ended OK) or
  // timeout (DEADLINE_EXCEEDED).
  absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> Await(int64_t min_version,
                                                               absl::Duration timeout);
  // The newest weights so far (nullptr: none yet), without waiting; the
  // call's final status once it has ended.
  absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> Latest();

 private:
  bool ReadyLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  grpc::ClientContext ctx_;
  std::thread reader_;
  absl::Mutex mu_;
  std::shared_ptr<const v1::HeadWeights> latest_ ABSL_GUARDED_BY(mu_);
  int64_t min_version_ ABSL_GUARDED_BY(mu_) = 0;
  bool ended_ ABSL_GUARDED_BY(mu_) = false;
  absl::Status end_status_ ABSL_GUARDED_BY(mu_);
};

// One long-lived StreamTransitions call. Not thread-safe; one per session.
class TransitionStream {
 public:
  TransitionStream(v1::Learner::Stub* stub, const std::string& token = "");
  ~TransitionStream();

  // Sends one batch as is (its sequence included) and waits for its ack.
  // On failure returns the call's final status.
  absl::StatusOr<v1::TransitionAck> SendBatch(const v1::TransitionBatch& batch);

 private:
  absl::Status FinishWithError();

  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::TransitionBatch, v1::TransitionAck>> stream_;
  bool broken_ = false;
};

// An actor incarnation's unacknowledged batches, kept across reconnects.
// Each batch gets the next sequence number of the incarnation when it is
// added; Flush sends every pending batch in order and forgets each once
// acked, so a batch cut off by a broken connection is sent again on the
// next one (the learner recognises the ones it already has by sequence).
class Outbox {
 public:
  Outbox(std::string actor_id, uint64_t incarnation);

  // Queues transitions (each carrying its policy_version) in batches of at
  // most batch_size; if iteration_end, the last batch (possibly empty) ends
  // the actor's iteration of `version` with `summary`.
  void Add(const std::vector<ChunkTransition>& transitions, int batch_size, bool iteration_end,
           int64_t version, const v1::IterationSummary& summary);
  // Sends every pending batch on stream, in order; stops at the first error.
  absl::Status Flush(TransitionStream* stream);
  // Drops every pending batch (the learner restarted and lost them anyway).
  void Clear() { pending_.clear(); }

  size_t pending() const { return pending_.size(); }
  int64_t resent() const { return resent_; }
  // Totals from the acks.
  int64_t accepted() const { return accepted_; }
  int64_t stale() const { return stale_; }
  int64_t duplicate() const { return duplicate_; }
  int64_t last_ack_version() const { return last_ack_version_; }

 private:
  struct Pending {
    v1::TransitionBatch batch;
    bool sent = false;  // written at least once (a later Flush is a re-send)
  };
  std::string actor_id_;
  uint64_t incarnation_;
  uint64_t sequence_ = 0;
  std::vector<Pending> pending_;
  int64_t resent_ = 0, accepted_ = 0, stale_ = 0, duplicate_ = 0;
  int64_t last_ack_version_ = -1;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_CLIENT_LEARNER_CLIENT_H_
