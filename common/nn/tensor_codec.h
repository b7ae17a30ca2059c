// Model parameters to and from dehp.v1.Tensor messages (name, shape, float
// data): the one codec behind every checkpoint kind (base policy, learner,
// head) and the head weights the learner pushes to actors.
#ifndef DEHP_COMMON_NN_TENSOR_CODEC_H_
#define DEHP_COMMON_NN_TENSOR_CODEC_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "common/nn/tensor.h"
#include "dehp/v1/checkpoint.pb.h"

namespace dehp::nn {

// Copies the named parameters into proto tensors (names and exported shapes).
void ExportTensors(const ParameterList<float>& params,
                   google::protobuf::RepeatedPtrField<v1::Tensor>* out);
// Per-parameter state with the parameters' names and shapes (e.g. Adam
// moments), values[i] belonging to params[i].
void ExportMatrices(const ParameterList<float>& params, const std::vector<MatrixF>& values,
                    google::protobuf::RepeatedPtrField<v1::Tensor>* out);

// Moves every tensor's values from `data` to `data_f16` (half precision,
// rounded to nearest even; common/nn/half.h). For frozen policies whose float32
// weights are too large to commit; the policy then runs on the rounded values.
// Tensors already at half precision are kept. INVALID_ARGUMENT, and nothing
// changes, if a value is not finite or beyond half's range (|v| >= 65520).
absl::Status ConvertTensorsToHalf(google::protobuf::RepeatedPtrField<v1::Tensor>* tensors);

// Fills params from tensors by name. Every parameter must be present with its
// exact shape and finite values, as float32 (`data`) or as half precision
// (`data_f16`, widened exactly), never both; extra names are an error. On
// error params are untouched. `what` prefixes messages (e.g. the file name).
absl::Status ImportTensors(const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors,
                           const ParameterList<float>& params, const std::string& what);

}  // namespace dehp::nn

#endif  // DEHP_COMMON_NN_TENSOR_CODEC_H_
