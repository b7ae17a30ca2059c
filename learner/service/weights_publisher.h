// Fans versioned head weights out to every StreamWeights call. Each call is
// a WeightsWriter; all writer state is guarded by the publisher's mutex, and
// gRPC operations are started only after it is released (a reaction may run
// on the starting thread). A writer always catches up to the newest version:
// versions published while a write is in flight are skipped, not queued.
// Each version is serialised once, at Publish, whatever the subscriber count
// (the call is a raw-bytes method; see learner_service.h).
#ifndef DEHP_LEARNER_SERVICE_WEIGHTS_PUBLISHER_H_
#define DEHP_LEARNER_SERVICE_WEIGHTS_PUBLISHER_H_

#include <functional>
#include <memory>
#include <set>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "dehp/v1/service.grpc.pb.h"

namespace dehp::service {

class WeightsPublisher;

// The reactor of one StreamWeights call; deletes itself in OnDone.
class WeightsWriter : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  // on_done (optional) runs when the call has ended.
  explicit WeightsWriter(WeightsPublisher* publisher, std::function<void()> on_done = nullptr);

  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  friend class WeightsPublisher;
  WeightsPublisher* publisher_;
  std::function<void()> on_done_;
  // Guarded by publisher_->mu_ (not expressible as an annotation here).
  std::shared_ptr<const v1::HeadWeights> sending_;
  grpc::ByteBuffer sending_bytes_;  // sending_, serialised (a reference to latest_bytes_)
  int64_t sent_version_ = -1;
  bool finished_ = false;
};

class WeightsPublisher {
 public:
  // Makes `weights` the newest version and starts writing it to every idle
  // writer.
  void Publish(std::shared_ptr<const v1::HeadWeights> weights);
  // Ends every call with UNAVAILABLE once it holds the newest version; new
  // calls end at once.
  void Close();
  // Blocks until every writer has finished (or timeout); true if all did.
  bool AwaitAllFinished(absl::Duration timeout);

  std::shared_ptr<const v1::HeadWeights> latest() const;

  // For WeightsWriter and the service.
  void Attach(WeightsWriter* w);
  void WriteDone(WeightsWriter* w, bool ok);
  void Cancelled(WeightsWriter* w);
  void Detach(WeightsWriter* w);

 private:
  // What to do with a writer after its state changed under mu_.
  enum class Next { kNothing, kWrite, kFinishOk, kFinishUnavailable };
  Next NextLocked(WeightsWriter* w) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool NoWritersLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return writers_.empty(); }
  static void Apply(WeightsWriter* w, Next next);

  mutable absl::Mutex mu_;
  std::shared_ptr<const v1::HeadWeights> latest_ ABSL_GUARDED_BY(mu_);
  grpc::ByteBuffer latest_bytes_ ABSL_GUARDED_BY(mu_);
  std::set<WeightsWriter*> writers_ ABSL_GUARDED_BY(mu_);
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_WEIGHTS_PUBLISHER_H_
