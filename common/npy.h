// Reading and writing NumPy .npy files (format 1.0/2.0, little-endian,
// C order): the exchange format with the PyTorch reference and with DPPO
// state dicts converted by tools/reference/dppo_weights.py.
#ifndef DEHP_COMMON_NPY_H_
#define DEHP_COMMON_NPY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace dehp {

struct NpyArray {
  std::string descr;           // "<f4", "<f8" or "<i8"
  std::vector<int64_t> shape;  // empty for a scalar
  std::string bytes;           // raw little-endian data, C order

  int64_t num_elements() const;
  // Converts to float / int64; errors if the dtype does not convert.
  absl::StatusOr<std::vector<float>> AsFloat() const;
  absl::StatusOr<std::vector<int64_t>> AsInt64() const;
};

absl::StatusOr<NpyArray> ReadNpy(const std::string& path);

absl::Status WriteNpy(const std::string& path, const std::vector<int64_t>& shape,
                      const float* data);
absl::Status WriteNpy(const std::string& path, const std::vector<int64_t>& shape,
                      const double* data);
absl::Status WriteNpy(const std::string& path, const std::vector<int64_t>& shape,
                      const int64_t* data);

}  // namespace dehp

#endif  // DEHP_COMMON_NPY_H_
