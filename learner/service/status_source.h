// What GetStatus reports about learning (iteration, losses, rolling success,
// ...), from whoever drives it: the TrainingLoop, or for a benchmark that only
// ingests, a source that reports nothing on purpose.
#ifndef DEHP_LEARNER_SERVICE_STATUS_SOURCE_H_
#define DEHP_LEARNER_SERVICE_STATUS_SOURCE_H_

#include "dehp/v1/service.pb.h"

namespace dehp::service {

class StatusSource {
 public:
  virtual ~StatusSource() = default;
  // Fills the learning fields of status; called from gRPC threads.
  virtual void FillStatus(v1::LearnerStatus* status) const = 0;
};

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_STATUS_SOURCE_H_
