// Per-iteration metrics files (CSV with a header, or JSON lines with an
// "iteration" field) that a resumed run rewinds to its checkpoint so that no
// iteration appears twice.
#ifndef DEHP_COMMON_METRICS_FILE_H_
#define DEHP_COMMON_METRICS_FILE_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"

namespace dehp {

// Keeps the lines whose iteration is <= last (a CSV's first column, a JSON
// line's "iteration" value; a CSV header is always kept). A missing file is
// fine. Rewritten atomically.
absl::Status TruncateMetricsFile(const std::string& path, int64_t last, bool csv);

// v with `decimals` digits after the point, or null when v is NaN or Inf:
// a metrics line stays valid JSON whatever a loss did.
std::string JsonNumber(double v, int decimals);

// s as a JSON string literal, quotes and control characters escaped.
std::string JsonString(const std::string& s);

}  // namespace dehp

#endif  // DEHP_COMMON_METRICS_FILE_H_
