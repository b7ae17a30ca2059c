// Saving and loading the base policy as a dehp.v1.PolicyCheckpoint.
#ifndef DEHP_COMMON_DIFFUSION_POLICY_CHECKPOINT_H_
#define DEHP_COMMON_DIFFUSION_POLICY_CHECKPOINT_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/diffusion/policy.h"
#include "common/nn/tensor.h"
#include "common/nn/tensor_codec.h"
#include "dehp/v1/checkpoint.pb.h"

namespace dehp::diffusion {

// The tensor codec lives in common/nn/tensor_codec.h; these names stay for
// the callers that know it from here.
using nn::ExportMatrices;
using nn::ExportTensors;
using nn::ImportTensors;

// The policy's configuration, stats and sampling weights; `training` is
// optional resume state.
v1::PolicyCheckpoint MakePolicyCheckpoint(const DiffusionPolicy& policy, int64_t train_step,
                                          const std::string& task);

absl::Status SavePolicy(const std::string& path, const v1::PolicyCheckpoint& checkpoint);

// Builds a complete policy from a checkpoint message, or fails without
// returning a partial one.
absl::StatusOr<std::unique_ptr<DiffusionPolicy>> PolicyFromCheckpoint(
    const v1::PolicyCheckpoint& checkpoint, const std::string& what);

absl::StatusOr<std::unique_ptr<DiffusionPolicy>> LoadPolicy(const std::string& path,
                                                            v1::PolicyCheckpoint* raw = nullptr);

}  // namespace dehp::diffusion

#endif  // DEHP_COMMON_DIFFUSION_POLICY_CHECKPOINT_H_
