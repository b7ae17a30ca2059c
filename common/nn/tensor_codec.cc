#include "common/nn/tensor_codec.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/nn/half.h"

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

absl::Status ConvertTensorsToHalf(google::protobuf::RepeatedPtrField<v1::Tensor>* tensors) {
  // Check everything before changing anything.
  for (const v1::Tensor& t : *tensors) {
    for (float v : t.data()) {
      if (!std::isfinite(v) || std::abs(v) >= 65520.0f) {
        return absl::InvalidArgumentError(
            absl::StrCat("tensor '", t.name(), "' holds ", v,
                         ", which half precision cannot hold (|v| < 65520, finite)"));
      }
    }
  }
  for (v1::Tensor& t : *tensors) {
    if (t.data_size() == 0) continue;  // already half precision, or empty
    std::string bytes(2 * static_cast<size_t>(t.data_size()), '\0');
    for (int i = 0; i < t.data_size(); ++i) {
      const uint16_t h = FloatToHalf(t.data(i));
      bytes[2 * i] = static_cast<char>(h & 0xff);
      bytes[2 * i + 1] = static_cast<char>(h >> 8);
    }
    t.clear_data();
    t.set_data_f16(std::move(bytes));
  }
  return absl::OkStatus();
}

namespace {

// The tensor's values as float32, from `data` or `data_f16`.
std::vector<float> TensorFloats(const v1::Tensor& t) {
  if (t.data_f16().empty()) return std::vector<float>(t.data().begin(), t.data().end());
  const std::string& b = t.data_f16();
  std::vector<float> out(b.size() / 2);
  for (size_t i = 0; i < out.size(); ++i) {
    const auto lo = static_cast<unsigned char>(b[2 * i]);
    const auto hi = static_cast<unsigned char>(b[2 * i + 1]);
    out[i] = HalfToFloat(static_cast<uint16_t>(lo | (hi << 8)));
  }
  return out;
}

}  // namespace

absl::Status ImportTensors(const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors,
                           const ParameterList<float>& params, const std::string& what) {
  std::map<std::string, const v1::Tensor*> by_name;
  for (const v1::Tensor& t : tensors) {
    if (!by_name.emplace(t.name(), &t).second) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": tensor '", t.name(), "' appears twice"));
    }
  }
  // Validate everything before writing anything; each tensor is decoded once.
  std::vector<std::vector<float>> values;
  values.reserve(params.size());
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
    if (t.data_size() > 0 && !t.data_f16().empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          what, ": tensor '", p->name, "' holds both float32 and half-precision values"));
    }
    if (t.data_f16().size() % 2 != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": tensor '", p->name, "' has ", t.data_f16().size(),
                       " bytes of half-precision values, not a multiple of 2"));
    }
    const int64_t n = t.data_f16().empty() ? t.data_size() : t.data_f16().size() / 2;
    if (n != p->size()) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": tensor '", p->name, "' holds ", n,
                                                     " values for shape [",
                                                     absl::StrJoin(shape, ", "), "]"));
    }
    values.push_back(TensorFloats(t));
    for (float v : values.back()) {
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
  for (size_t i = 0; i < params.size(); ++i) {
    std::copy(values[i].begin(), values[i].end(), params[i]->value.data());
  }
  return absl::OkStatus();
}

}  // namespace dehp::nn
