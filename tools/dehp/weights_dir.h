// Weight directories: the exchange format with the PyTorch reference and
// DPPO (tools/reference/dppo_weights.py). Layout:
//   policy.textproto            dehp.v1.PolicySpec (model + sampler)
//   config.json                 the same fields, for the Python side
//   weights/<dppo key>.npy      float32, PyTorch shapes
//   norm/{obs,action}_{min,max}.npy
#ifndef DEHP_TOOLS_DEHP_WEIGHTS_DIR_H_
#define DEHP_TOOLS_DEHP_WEIGHTS_DIR_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/diffusion/policy.h"
#include "common/nn/tensor.h"

namespace dehp::cli {

absl::Status MakeDirs(const std::string& path);

// Writes a (rows, cols) float matrix as an .npy with the given shape.
absl::Status WriteMatrixNpy(const std::string& path, const nn::MatrixF& m,
                            const std::vector<int64_t>& shape);

absl::Status WriteWeightsDir(const std::string& dir, const diffusion::DiffusionPolicy& policy,
                             int batch_hint);

absl::StatusOr<std::unique_ptr<diffusion::DiffusionPolicy>> ReadWeightsDir(const std::string& dir);

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_WEIGHTS_DIR_H_
