#include "common/dehp/obs_bounds.h"

#include <algorithm>

namespace dehp {

ObsBounds SaneObsBounds(const std::vector<float>& min, const std::vector<float>& max,
                        double margin) {
  ObsBounds b;
  const size_t n = std::min(min.size(), max.size());
  b.lo.resize(n);
  b.hi.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double lo = min[i], hi = max[i], range = hi - lo;
    b.lo[i] = static_cast<float>(lo - margin * range - kSaneObsSlack);
    b.hi[i] = static_cast<float>(hi + margin * range + kSaneObsSlack);
  }
  return b;
}

}  // namespace dehp
