// The dehp.v1.Learner gRPC service on the callback API. Reactions never
// block: a batch is validated and handed to the IterationBuffer (a short
// critical section); learning happens on the TrainingLoop thread. Every call
// is checked for the bearer token first (server_security.h).
//
// Every method is registered as a raw-bytes method and decodes its own
// requests: gRPC's generated callback handlers answer an undecodable request
// with UNIMPLEMENTED (unary) or end the stream with OK, which tells a client
// nothing. Here an undecodable request gets INVALID_ARGUMENT and is counted
// (LearnerStatus.rejected_requests).
#ifndef DEHP_LEARNER_SERVICE_LEARNER_SERVICE_H_
#define DEHP_LEARNER_SERVICE_LEARNER_SERVICE_H_

#include <functional>
#include <string>

#include "absl/time/time.h"
#include "dehp/v1/service.grpc.pb.h"
#include "learner/service/evaluation_board.h"
#include "learner/service/iteration_buffer.h"
#include "learner/service/status_source.h"
#include "learner/service/training_loop.h"
#include "learner/service/transition_validator.h"
#include "learner/service/weights_publisher.h"

namespace dehp::service {

struct LearnerServiceOptions {
  std::string task;
  TransitionShape shape;
  uint32_t base_policy_crc32c = 0;
  // Resolved (its mode and max_policy_lag included); sent to actors on
  // Register.
  v1::TrainConfig train_config;
  double gamma = 0.0;                // resolved PPO discount
  double heartbeat_seconds = 0.0;    // actors send a heartbeat this often while silent
  uint64_t learner_incarnation = 0;  // random per process start
  std::string token;                 // required on every call if not empty
  bool status_open = false;          // GetStatus without the token
  // Whether clients authenticate (token or mTLS). Without it, Shutdown is
  // accepted from loopback peers only.
  bool client_auth = false;
  // Called (once or more, from a gRPC thread) when a client asks to drain.
  std::function<void(const std::string& reason)> request_drain;
};

using RawLearnerService = v1::Learner::WithRawCallbackMethod_Register<
    v1::Learner::WithRawCallbackMethod_StreamTransitions<
        v1::Learner::WithRawCallbackMethod_StreamWeights<
            v1::Learner::WithRawCallbackMethod_GetStatus<
                v1::Learner::WithRawCallbackMethod_Shutdown<
                    v1::Learner::WithRawCallbackMethod_ReportEvaluation<v1::Learner::Service>>>>>>;

class LearnerService final : public RawLearnerService {
 public:
  // Pointers and references are borrowed and must outlive the server.
  // `learning` fills GetStatus's learning fields (the TrainingLoop; a
  // benchmark that only ingests passes a source that reports nothing).
  // evaluations may be null: ReportEvaluation is then UNIMPLEMENTED.
  LearnerService(LearnerServiceOptions options, IterationBuffer* buffer,
                 WeightsPublisher* publisher, const StatusSource& learning,
                 EvaluationBoard* evaluations = nullptr);

  grpc::ServerUnaryReactor* Register(grpc::CallbackServerContext* ctx,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;
  grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* StreamTransitions(
      grpc::CallbackServerContext* ctx) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* StreamWeights(
      grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* request) override;
  grpc::ServerUnaryReactor* GetStatus(grpc::CallbackServerContext* ctx,
                                      const grpc::ByteBuffer* request,
                                      grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* Shutdown(grpc::CallbackServerContext* ctx,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ReportEvaluation(grpc::CallbackServerContext* ctx,
                                             const grpc::ByteBuffer* request,
                                             grpc::ByteBuffer* response) override;

  const LearnerServiceOptions& options() const { return options_; }
  IterationBuffer* buffer() const { return buffer_; }
  void CountRejected();         // a well-formed but invalid batch or request
  void CountUndecodable();      // bytes that are no message of the method's type
  void CountListenerRestart();  // the server was rebuilt (listener_watchdog.h)

 private:
  // The typed handlers behind the raw methods.
  grpc::Status DoRegister(grpc::CallbackServerContext* ctx, const v1::RegisterRequest& req,
                          v1::RegisterResponse* resp);
  grpc::Status DoGetStatus(v1::LearnerStatus* resp);
  grpc::Status DoShutdown(grpc::CallbackServerContext* ctx, const v1::ShutdownRequest& req);
  grpc::Status DoReportEvaluation(grpc::CallbackServerContext* ctx,
                                  const v1::EvaluationReport& req);
  // Whether ctx's client may change the run (Shutdown, ReportEvaluation):
  // with client authentication every authenticated caller, without it only
  // callers on this machine.
  bool MayControl(grpc::CallbackServerContext* ctx) const;
  // Decodes `request`, runs `handler(decoded, &response)` and encodes the
  // response; INVALID_ARGUMENT (counted) when `request` does not decode.
  template <typename Req, typename Resp, typename Handler>
  grpc::ServerUnaryReactor* Unary(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* request,
                                  grpc::ByteBuffer* response, Handler handler);

  const LearnerServiceOptions options_;
  IterationBuffer* buffer_;
  WeightsPublisher* publisher_;
  const StatusSource* learning_;
  EvaluationBoard* evaluations_;
  const absl::Time start_;
  absl::Mutex mu_;
  int64_t rejected_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t undecodable_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t listener_restarts_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_LEARNER_SERVICE_H_
