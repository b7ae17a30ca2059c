#include "common/thread_pool.h"

namespace dehp {

ThreadPool::ThreadPool(int num_threads) : num_threads_(num_threads < 1 ? 1 : num_threads) {
  // Worker 0 is the calling thread; the pool owns workers 1..N-1.
  for (int w = 1; w < num_threads_; ++w) threads_.emplace_back([this, w] { WorkerLoop(w); });
}

ThreadPool::~ThreadPool() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  for (std::thread& t : threads_) t.join();
}

void ThreadPool::RunIndices(int worker) {
  while (true) {
    const std::function<void(int, int)>* fn;
    int i;
    {
      absl::MutexLock lock(&mu_);
      if (fn_ == nullptr || next_ >= n_) return;
      i = next_++;
      fn = fn_;
    }
    (*fn)(i, worker);
    absl::MutexLock lock(&mu_);
    --pending_;
  }
}

void ThreadPool::WorkerLoop(int worker) {
  int seen = 0;
  while (true) {
    {
      absl::MutexLock lock(&mu_);
      auto ready = [this, &seen]()
                       ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stop_ || generation_ != seen; };
      mu_.Await(absl::Condition(&ready));
      if (stop_) return;
      seen = generation_;
    }
    RunIndices(worker);
  }
}

void ThreadPool::ParallelFor(int n, const std::function<void(int i, int worker)>& fn) {
  if (n <= 0) return;
  if (num_threads_ == 1) {
    for (int i = 0; i < n; ++i) fn(i, 0);
    return;
  }
  {
    absl::MutexLock lock(&mu_);
    fn_ = &fn;
    n_ = n;
    next_ = 0;
    pending_ = n;
    ++generation_;
  }
  RunIndices(0);
  absl::MutexLock lock(&mu_);
  auto done = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return pending_ == 0; };
  mu_.Await(absl::Condition(&done));
  fn_ = nullptr;
}

}  // namespace dehp
