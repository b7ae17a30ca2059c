// A fixed pool of worker threads running index-parallel loops.
//
// Work is split into indices by the caller, never by the pool, so results
// that depend only on the index are identical for any thread count.
#ifndef DEHP_COMMON_THREAD_POOL_H_
#define DEHP_COMMON_THREAD_POOL_H_

#include <functional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace dehp {

class ThreadPool {
 public:
  // num_threads >= 1; with 1 the loop runs on the calling thread.
  explicit ThreadPool(int num_threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int num_threads() const { return num_threads_; }

  // Runs fn(i, worker) for i in [0, n) and blocks until all have returned.
  // worker in [0, num_threads) identifies per-thread scratch. fn must not
  // throw. Not reentrant: one ParallelFor at a time per pool.
  void ParallelFor(int n, const std::function<void(int i, int worker)>& fn);

 private:
  void WorkerLoop(int worker);
  void RunIndices(int worker);

  const int num_threads_;
  std::vector<std::thread> threads_;
  absl::Mutex mu_;
  const std::function<void(int, int)>* fn_ ABSL_GUARDED_BY(mu_) = nullptr;
  int n_ ABSL_GUARDED_BY(mu_) = 0;
  int next_ ABSL_GUARDED_BY(mu_) = 0;
  int pending_ ABSL_GUARDED_BY(mu_) = 0;
  int generation_ ABSL_GUARDED_BY(mu_) = 0;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace dehp

#endif  // DEHP_COMMON_THREAD_POOL_H_
