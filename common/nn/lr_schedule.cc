#include "common/nn/lr_schedule.h"

#include <algorithm>
#include <cmath>

namespace dehp::nn {

double CosineSchedule::At(int64_t step) const {
  if (warmup_steps > 0 && step < warmup_steps) {
    return max_lr * static_cast<double>(step + 1) / static_cast<double>(warmup_steps);
  }
  const int64_t span = std::max<int64_t>(1, total_steps - warmup_steps);
  const double progress =
      std::min(1.0, static_cast<double>(step - warmup_steps) / static_cast<double>(span));
  return min_lr + 0.5 * (max_lr - min_lr) * (1.0 + std::cos(M_PI * progress));
}

}  // namespace dehp::nn
