#include "common/nn/tensor_codec.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace dehp::nn {

void ExportMatrices(const ParameterList<float>& params, const std::vector<MatrixF>& values,
                    google::protobuf::RepeatedPtrField<v1::Tensor>* out) {
  for (size_t i = 0; i < params.size(); ++i) {
    v1::Tensor* t = out->Add();
    t->set_name(params[i]->name);
    for (int64_t d : params[i]->shape) t->add_shape(d);
    t->mutable_data()->Add(values[i].data(), values[i].data() + values[i].size());
  }
}

void ExportTensors(const ParameterList<float>& params,
                   google::protobuf::RepeatedPtrField<v1::Tensor>* out) {
  out->Clear();
  for (const Parameter<float>* p : params) {
    v1::Tensor* t = out->Add();
    t->set_name(p->name);
    for (int64_t d : p->shape) t->add_shape(d);
    t->mutable_data()->Add(p->value.data(), p->value.data() + p->value.size());
  }
}

absl::Status ImportTensors(const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors,
                           const ParameterList<float>& params, const std::string& what) {
  std::map<std::string, const v1::Tensor*> by_name;
  for (const v1::Tensor& t : tensors) {
    if (!by_name.emplace(t.name(), &t).second) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": tensor '", t.name(), "' appears twice"));
    }
  }
  // Validate everything before writing anything.
  for (const Parameter<float>* p : params) {
    auto it = by_name.find(p->name);
    if (it == by_name.end()) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": missing tensor '", p->name, "'"));
    }
    const v1::Tensor& t = *it->second;
    const std::vector<int64_t> shape(t.shape().begin(), t.shape().end());
    if (shape != p->shape) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": tensor '", p->name, "' has shape [", absl::StrJoin(shape, ", "),
                       "], the model expects [", absl::StrJoin(p->shape, ", "), "]"));
    }
    if (t.data_size() != p->size()) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": tensor '", p->name, "' holds ",
                                                     t.data_size(), " values for shape [",
                                                     absl::StrJoin(shape, ", "), "]"));
    }
    for (float v : t.data()) {
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError(
            absl::StrCat(what, ": tensor '", p->name, "' holds NaN or Inf"));
      }
    }
  }
  if (by_name.size() != params.size()) {
    std::vector<std::string> extra;
    for (const auto& [name, t] : by_name) {
      bool known = false;
      for (const Parameter<float>* p : params) known |= p->name == name;
      if (!known) extra.push_back(name);
    }
    return absl::InvalidArgumentError(absl::StrCat(
        what, ": unexpected tensors for this model config: ", absl::StrJoin(extra, ", ")));
  }
  for (Parameter<float>* p : params) {
    const v1::Tensor& t = *by_name[p->name];
    std::copy(t.data().begin(), t.data().end(), p->value.data());
  }
  return absl::OkStatus();
}

}  // namespace dehp::nn
