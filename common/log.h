// Log lines of the long-running processes (dehp-learner, dehp-actor, the
// learner service): "2026-12-17 12:34:56.789 I dehp-learner: message", local
// time to the millisecond and a level letter (I info, W warning, E error).
// Info goes to stdout, warnings and errors to stderr; each line is written
// with one call and flushed, so lines of several threads never interleave
// and a log file is current when a process dies.
#ifndef DEHP_COMMON_LOG_H_
#define DEHP_COMMON_LOG_H_

#include "absl/base/attributes.h"

namespace dehp {

enum class LogLevel : char { kInfo = 'I', kWarning = 'W', kError = 'E' };

// printf-style; a trailing newline in format is optional.
void Log(LogLevel level, const char* format, ...) ABSL_PRINTF_ATTRIBUTE(2, 3);

}  // namespace dehp

#endif  // DEHP_COMMON_LOG_H_
