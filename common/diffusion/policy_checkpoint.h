// Saving and loading the base policy as a dehp.v1.PolicyCheckpoint.
#ifndef DEHP_COMMON_DIFFUSION_POLICY_CHECKPOINT_H_
#define DEHP_COMMON_DIFFUSION_POLICY_CHECKPOINT_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/diffusion/policy.h"
#include "common/nn/tensor.h"
#include "dehp/v1/checkpoint.pb.h"

namespace dehp::diffusion {

// Copies the named parameters into proto tensors (names and exported shapes).
void ExportTensors(const nn::ParameterList<float>& params,
                   google::protobuf::RepeatedPtrField<v1::Tensor>* out);
// Per-parameter state with the parameters' names and shapes (e.g. Adam
// moments), values[i] belonging to params[i].
void ExportMatrices(const nn::ParameterList<float>& params, const std::vector<nn::MatrixF>& values,
                    google::protobuf::RepeatedPtrField<v1::Tensor>* out);

// Fills params from tensors by name. Every parameter must be present with its
// exact shape and finite values; extra names are an error. On error params
// are untouched. `what` prefixes messages (e.g. the file name).
absl::Status ImportTensors(const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors,
                           const nn::ParameterList<float>& params, const std::string& what);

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
