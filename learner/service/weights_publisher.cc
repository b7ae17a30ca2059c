#include "learner/service/weights_publisher.h"

#include <utility>
#include <vector>

#include "grpcpp/impl/codegen/proto_utils.h"

namespace dehp::service {

WeightsWriter::WeightsWriter(WeightsPublisher* publisher, std::function<void()> on_done)
    : publisher_(publisher), on_done_(std::move(on_done)) {
  publisher_->Attach(this);
}

void WeightsWriter::OnWriteDone(bool ok) { publisher_->WriteDone(this, ok); }
void WeightsWriter::OnCancel() { publisher_->Cancelled(this); }
void WeightsWriter::OnDone() {
  if (on_done_) on_done_();
  publisher_->Detach(this);
  delete this;
}

WeightsPublisher::Next WeightsPublisher::NextLocked(WeightsWriter* w) {
  if (w->finished_ || w->sending_ != nullptr) return Next::kNothing;
  if (latest_ != nullptr && latest_->version() > w->sent_version_) {
    w->sending_ = latest_;
    w->sending_bytes_ = latest_bytes_;
    return Next::kWrite;
  }
  if (closed_) {
    w->finished_ = true;
    return Next::kFinishUnavailable;
  }
  return Next::kNothing;
}

void WeightsPublisher::Apply(WeightsWriter* w, Next next) {
  switch (next) {
    case Next::kWrite:
      // sending_bytes_ stays untouched until this write's OnWriteDone.
      w->StartWrite(&w->sending_bytes_);
      break;
    case Next::kFinishOk:
      w->Finish(grpc::Status::OK);
      break;
    case Next::kFinishUnavailable:
      w->Finish(grpc::Status(grpc::StatusCode::UNAVAILABLE, "learner is draining"));
      break;
    case Next::kNothing:
      break;
  }
}

void WeightsPublisher::Attach(WeightsWriter* w) {
  Next next;
  {
    absl::MutexLock lock(&mu_);
    writers_.insert(w);
    next = NextLocked(w);
  }
  Apply(w, next);
}

void WeightsPublisher::WriteDone(WeightsWriter* w, bool ok) {
  Next next;
  {
    absl::MutexLock lock(&mu_);
    if (ok) w->sent_version_ = w->sending_->version();
    w->sending_.reset();
    w->sending_bytes_.Clear();
    if (!ok) {
      // The client went away; nothing more can be written.
      next = w->finished_ ? Next::kNothing : Next::kFinishOk;
      w->finished_ = true;
    } else {
      next = NextLocked(w);
    }
  }
  Apply(w, next);
}

void WeightsPublisher::Cancelled(WeightsWriter* w) {
  bool finish = false;
  {
    absl::MutexLock lock(&mu_);
    // With a write in flight, its failed completion finishes the call.
    if (!w->finished_ && w->sending_ == nullptr) {
      w->finished_ = true;
      finish = true;
    }
  }
  if (finish) w->Finish(grpc::Status::CANCELLED);
}

void WeightsPublisher::Detach(WeightsWriter* w) {
  absl::MutexLock lock(&mu_);
  writers_.erase(w);
}

void WeightsPublisher::Publish(std::shared_ptr<const v1::HeadWeights> weights) {
  grpc::ByteBuffer bytes;
  bool own = false;
  // Serialising a message this service built cannot fail.
  static_cast<void>(grpc::SerializationTraits<v1::HeadWeights>::Serialize(*weights, &bytes, &own));
  std::vector<std::pair<WeightsWriter*, Next>> todo;
  {
    absl::MutexLock lock(&mu_);
    latest_ = std::move(weights);
    latest_bytes_ = std::move(bytes);
    for (WeightsWriter* w : writers_) todo.emplace_back(w, NextLocked(w));
  }
  // A writer with kWrite keeps its `sending_bytes_` until its OnWriteDone,
  // and cannot reach OnDone before that, so the pointers stay valid here.
  for (auto& [w, next] : todo) Apply(w, next);
}

void WeightsPublisher::Close() {
  std::vector<std::pair<WeightsWriter*, Next>> todo;
  {
    absl::MutexLock lock(&mu_);
    closed_ = true;
    for (WeightsWriter* w : writers_) todo.emplace_back(w, NextLocked(w));
  }
  for (auto& [w, next] : todo) Apply(w, next);
}

bool WeightsPublisher::AwaitAllFinished(absl::Duration timeout) {
  absl::MutexLock lock(&mu_);
  return mu_.AwaitWithTimeout(absl::Condition(this, &WeightsPublisher::NoWritersLocked), timeout);
}

std::shared_ptr<const v1::HeadWeights> WeightsPublisher::latest() const {
  absl::MutexLock lock(&mu_);
  return latest_;
}

}  // namespace dehp::service
