// A whole learner for tests: buffer, weights publisher, LearnerService and,
// given a DehpLearner, a TrainingLoop, served on an in-process gRPC server
// (grpc::Server::InProcessChannel): no ports, no processes.
#ifndef DEHP_TESTS_LEARNER_SERVICE_IN_PROCESS_LEARNER_H_
#define DEHP_TESTS_LEARNER_SERVICE_IN_PROCESS_LEARNER_H_

#include <memory>
#include <string>

#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "grpcpp/grpcpp.h"
#include "learner/dehp_learner.h"
#include "learner/service/iteration_buffer.h"
#include "learner/service/learner_service.h"
#include "learner/service/training_loop.h"
#include "learner/service/weights_publisher.h"

namespace dehp::service {

struct InProcessLearnerConfig {
  IterationBufferOptions buffer;
  // Task, shape and train config as the test wants; request_drain, if left
  // empty, records the reason (drain_reason()).
  LearnerServiceOptions service;
  // With a learner, a TrainingLoop (these options) learns what the buffer
  // collects; without one, GetStatus has no learning fields.
  DehpLearner* learner = nullptr;
  TrainingLoopOptions loop;
};

class InProcessLearner {
 public:
  explicit InProcessLearner(InProcessLearnerConfig c) {
    buffer_ = std::make_unique<IterationBuffer>(c.buffer, 0);
    if (c.learner != nullptr) {
      loop_ = std::make_unique<TrainingLoop>(c.loop, c.learner, buffer_.get(), &publisher_);
    }
    if (!c.service.request_drain) {
      c.service.request_drain = [this](const std::string& reason) {
        absl::MutexLock lock(&mu_);
        drain_reason_ = reason;
      };
    }
    const StatusSource& learning =
        loop_ != nullptr ? static_cast<const StatusSource&>(*loop_) : no_learning_;
    service_ = std::make_unique<LearnerService>(c.service, buffer_.get(), &publisher_, learning);
    grpc::ServerBuilder builder;
    builder.RegisterService(service_.get());
    server_ = builder.BuildAndStart();
    channel_ = server_->InProcessChannel(grpc::ChannelArguments());
    if (loop_ != nullptr) loop_->Start();
  }
  ~InProcessLearner() {
    buffer_->Close();
    if (loop_ != nullptr) loop_->Join();
    publisher_.Close();
    server_->Shutdown(absl::ToChronoTime(absl::Now() + absl::Seconds(2)));
  }

  std::unique_ptr<v1::Learner::Stub> Stub() { return v1::Learner::NewStub(channel_); }
  std::shared_ptr<grpc::Channel> channel() { return channel_; }
  IterationBuffer* buffer() { return buffer_.get(); }
  WeightsPublisher* publisher() { return &publisher_; }
  TrainingLoop* loop() { return loop_.get(); }
  std::string drain_reason() {
    absl::MutexLock lock(&mu_);
    return drain_reason_;
  }

 private:
  struct NoLearning : StatusSource {
    void FillStatus(v1::LearnerStatus*) const override {}
  };
  NoLearning no_learning_;
  std::unique_ptr<IterationBuffer> buffer_;
  WeightsPublisher publisher_;
  std::unique_ptr<TrainingLoop> loop_;
  std::unique_ptr<LearnerService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  absl::Mutex mu_;
  std::string drain_reason_ ABSL_GUARDED_BY(mu_);
};

}  // namespace dehp::service

#endif  // DEHP_TESTS_LEARNER_SERVICE_IN_PROCESS_LEARNER_H_
