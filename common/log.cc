#include "common/log.h"

#include <cstdarg>
#include <cstdio>
#include <string>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace dehp {

void Log(LogLevel level, const char* format, ...) {
  std::string line = absl::FormatTime("%Y-%m-%d %H:%M:%E3S", absl::Now(), absl::LocalTimeZone());
  line += ' ';
  line += static_cast<char>(level);
  line += ' ';
  va_list args;
  va_start(args, format);
  va_list copy;
  va_copy(copy, args);
  const int n = std::vsnprintf(nullptr, 0, format, copy);
  va_end(copy);
  if (n > 0) {
    const size_t at = line.size();
    line.resize(at + static_cast<size_t>(n) + 1);
    std::vsnprintf(&line[at], static_cast<size_t>(n) + 1, format, args);
    line.resize(at + static_cast<size_t>(n));
  }
  va_end(args);
  if (line.empty() || line.back() != '\n') line += '\n';
  FILE* out = level == LogLevel::kInfo ? stdout : stderr;
  std::fwrite(line.data(), 1, line.size(), out);
  std::fflush(out);
}

}  // namespace dehp
