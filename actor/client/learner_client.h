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

// A channel to target ("host:port") with short reconnect backoff (the
// actor's own backoff decides how often to retry) and message limits.
std::shared_ptr<grpc::Channel> MakeLearnerChannel(const std::string& target, int max_message_mb);

// The wire form of a transition.
v1::ChunkTransitionProto ToProto(const ChunkTransition& c, int64_t policy_version);

// Fail-fast unary calls: a learner that is down gives UNAVAILABLE at once.
absl::StatusOr<v1::RegisterResponse> Register(v1::Learner::Stub* stub,
                                              const v1::RegisterRequest& request,
                                              absl::Duration timeout);
absl::StatusOr<v1::LearnerStatus> GetStatus(v1::Learner::Stub* stub, absl::Duration timeout);

// A StreamWeights call read by its own thread; the newest weights are kept.
class WeightsSubscription {
 public:
  WeightsSubscription(v1::Learner::Stub* stub, const std::string& actor_id);
  // Cancels the call and joins the reader.
  ~WeightsSubscription();

  // Blocks until weights of version >= min_version have arrived (returns the
  // newest), the call ended (its status; UNAVAILABLE if it ended OK) or
  // timeout (DEADLINE_EXCEEDED).
  absl::StatusOr<std::shared_ptr<const v1::HeadWeights>> Await(int64_t min_version,
                                                               absl::Duration timeout);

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
  TransitionStream(v1::Learner::Stub* stub, std::string actor_id, uint64_t incarnation);
  ~TransitionStream();

  // Sends transitions (all sampled by head `version`) in batches of at most
  // batch_size, the last one marked iteration_end with the summary, and
  // waits for every ack. On failure returns the call's final status.
  absl::Status SendIteration(const std::vector<ChunkTransition>& transitions, int64_t version,
                             const v1::IterationSummary& summary, int batch_size);
  // Sends one batch as is and waits for its ack (tests send malformed ones).
  absl::StatusOr<v1::TransitionAck> SendBatch(v1::TransitionBatch batch);

 private:
  absl::Status FinishWithError();

  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::TransitionBatch, v1::TransitionAck>> stream_;
  std::string actor_id_;
  uint64_t incarnation_;
  uint64_t sequence_ = 0;
  bool broken_ = false;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_CLIENT_LEARNER_CLIENT_H_
