#include "learner/service/serial_worker.h"

#include <pthread.h>

#include <utility>

namespace dehp::service {

SerialWorker::SerialWorker(std::string name, size_t max_pending)
    : max_pending_(max_pending < 1 ? 1 : max_pending) {
  thread_ = std::thread([this] { Run(); });
  // Linux limits thread names to 15 characters.
  pthread_setname_np(thread_.native_handle(), name.substr(0, 15).c_str());
}

SerialWorker::~SerialWorker() {
  Drain();
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  thread_.join();
}

void SerialWorker::Post(std::function<void()> job) {
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(this, &SerialWorker::HasRoom));
  queue_.push_back(std::move(job));
}

void SerialWorker::Drain() {
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(this, &SerialWorker::Idle));
}

size_t SerialWorker::pending() const {
  absl::MutexLock lock(&mu_);
  return queue_.size() + (running_job_ ? 1 : 0);
}

bool SerialWorker::HasRoom() const { return queue_.size() < max_pending_; }
bool SerialWorker::Idle() const { return queue_.empty() && !running_job_; }
bool SerialWorker::HasWorkOrStop() const { return stop_ || !queue_.empty(); }

void SerialWorker::Run() {
  while (true) {
    std::function<void()> job;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(this, &SerialWorker::HasWorkOrStop));
      if (queue_.empty()) return;  // stop_, with nothing left
      job = std::move(queue_.front());
      queue_.pop_front();
      running_job_ = true;
    }
    job();
    absl::MutexLock lock(&mu_);
    running_job_ = false;
  }
}

}  // namespace dehp::service
