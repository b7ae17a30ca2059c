// CRC-32C (Castagnoli), used to detect corrupted checkpoint payloads.
#ifndef DEHP_COMMON_CRC32C_H_
#define DEHP_COMMON_CRC32C_H_

#include <cstdint>

#include "absl/strings/string_view.h"

namespace dehp {

uint32_t Crc32c(absl::string_view data);

}  // namespace dehp

#endif  // DEHP_COMMON_CRC32C_H_
