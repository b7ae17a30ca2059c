// One background thread that runs posted jobs one at a time, in the order
// they were posted. The training loop hands it what would otherwise hold up
// learning: serialising and fanning out the new weights, appending the
// metrics row, writing a checkpoint (serialise, fsync, rename).
//
// At most `max_pending` jobs wait; Post blocks beyond that, so a disk slower
// than learning slows learning instead of growing memory. Drain waits until
// every job posted so far has run. The destructor drains, then stops the
// thread. Post, Drain and pending are safe from any thread; jobs must not
// post to their own worker.
#ifndef DEHP_LEARNER_SERVICE_SERIAL_WORKER_H_
#define DEHP_LEARNER_SERVICE_SERIAL_WORKER_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace dehp::service {

class SerialWorker {
 public:
  // `name` appears in nothing but a debugger's thread list (pthread name).
  SerialWorker(std::string name, size_t max_pending);
  ~SerialWorker();
  SerialWorker(const SerialWorker&) = delete;
  SerialWorker& operator=(const SerialWorker&) = delete;

  void Post(std::function<void()> job) ABSL_LOCKS_EXCLUDED(mu_);
  void Drain() ABSL_LOCKS_EXCLUDED(mu_);
  // Jobs posted and not yet finished (the running one included).
  size_t pending() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  void Run();
  bool HasRoom() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool Idle() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool HasWorkOrStop() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const size_t max_pending_;
  mutable absl::Mutex mu_;
  std::deque<std::function<void()>> queue_ ABSL_GUARDED_BY(mu_);
  bool running_job_ ABSL_GUARDED_BY(mu_) = false;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_SERIAL_WORKER_H_
