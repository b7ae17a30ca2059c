// Learning-rate schedule: linear warmup from 0 to max_lr over warmup_steps,
// then cosine decay to min_lr at total_steps (held there afterwards).
#ifndef DEHP_COMMON_NN_LR_SCHEDULE_H_
#define DEHP_COMMON_NN_LR_SCHEDULE_H_

#include <cstdint>

namespace dehp::nn {

struct CosineSchedule {
  double max_lr = 1e-4;
  double min_lr = 0.0;
  int64_t warmup_steps = 0;
  int64_t total_steps = 1;

  // Learning rate for the update with 0-based index `step`.
  double At(int64_t step) const;
};

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_LR_SCHEDULE_H_
