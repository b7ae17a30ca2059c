// Whole-file reads and atomic writes.
#ifndef DEHP_COMMON_FILE_IO_H_
#define DEHP_COMMON_FILE_IO_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace dehp {

absl::StatusOr<std::string> ReadFile(const std::string& path);

// Writes to "<path>.tmp.<pid>", fsyncs, then renames over path, so a reader
// sees either the old file or the complete new one, never a partial one.
absl::Status WriteFileAtomic(const std::string& path, absl::string_view contents);

}  // namespace dehp

#endif  // DEHP_COMMON_FILE_IO_H_
