#include "common/diffusion/policy_checkpoint.h"

#include <cmath>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/checkpoint.h"

namespace dehp::diffusion {

void ExportMatrices(const nn::ParameterList<float>& params, const std::vector<nn::MatrixF>& values,
                    google::protobuf::RepeatedPtrField<v1::Tensor>* out) {
  for (size_t i = 0; i < params.size(); ++i) {
    v1::Tensor* t = out->Add();
    t->set_name(params[i]->name);
    for (int64_t d : params[i]->shape) t->add_shape(d);
    t->mutable_data()->Add(values[i].data(), values[i].data() + values[i].size());
  }
}

void ExportTensors(const nn::ParameterList<float>& params,
                   google::protobuf::RepeatedPtrField<v1::Tensor>* out) {
  out->Clear();
  for (const nn::Parameter<float>* p : params) {
    v1::Tensor* t = out->Add();
    t->set_name(p->name);
    for (int64_t d : p->shape) t->add_shape(d);
    t->mutable_data()->Add(p->value.data(), p->value.data() + p->value.size());
  }
}

absl::Status ImportTensors(const google::protobuf::RepeatedPtrField<v1::Tensor>& tensors,
                           const nn::ParameterList<float>& params, const std::string& what) {
  std::map<std::string, const v1::Tensor*> by_name;
  for (const v1::Tensor& t : tensors) {
    if (!by_name.emplace(t.name(), &t).second) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": tensor '", t.name(), "' appears twice"));
    }
  }
  // Validate everything before writing anything.
  for (const nn::Parameter<float>* p : params) {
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
      for (const nn::Parameter<float>* p : params) known |= p->name == name;
      if (!known) extra.push_back(name);
    }
    return absl::InvalidArgumentError(absl::StrCat(
        what, ": unexpected tensors for this model config: ", absl::StrJoin(extra, ", ")));
  }
  for (nn::Parameter<float>* p : params) {
    const v1::Tensor& t = *by_name[p->name];
    std::copy(t.data().begin(), t.data().end(), p->value.data());
  }
  return absl::OkStatus();
}

v1::PolicyCheckpoint MakePolicyCheckpoint(const DiffusionPolicy& policy, int64_t train_step,
                                          const std::string& task) {
  v1::PolicyCheckpoint ckpt;
  *ckpt.mutable_model() = policy.model().config();
  *ckpt.mutable_sampler() = policy.sampler_config();
  *ckpt.mutable_norm() = policy.norm_stats();
  ExportTensors(policy.model().parameters(), ckpt.mutable_weights());
  ckpt.set_train_step(train_step);
  ckpt.set_task(task);
  return ckpt;
}

absl::Status SavePolicy(const std::string& path, const v1::PolicyCheckpoint& checkpoint) {
  return WriteCheckpoint(path, checkpoint);
}

absl::StatusOr<std::unique_ptr<DiffusionPolicy>> PolicyFromCheckpoint(
    const v1::PolicyCheckpoint& ckpt, const std::string& what) {
  absl::StatusOr<std::unique_ptr<DiffusionPolicy>> policy =
      DiffusionPolicy::Create(ckpt.model(), ckpt.sampler(), ckpt.norm());
  if (!policy.ok()) {
    return absl::Status(policy.status().code(),
                        absl::StrCat(what, ": ", policy.status().message()));
  }
  absl::Status s = ImportTensors(ckpt.weights(), (*policy)->model().parameters(), what);
  if (!s.ok()) return s;
  return policy;
}

absl::StatusOr<std::unique_ptr<DiffusionPolicy>> LoadPolicy(const std::string& path,
                                                            v1::PolicyCheckpoint* raw) {
  v1::PolicyCheckpoint ckpt;
  absl::Status s = ReadCheckpoint(path, &ckpt);
  if (!s.ok()) return s;
  absl::StatusOr<std::unique_ptr<DiffusionPolicy>> policy =
      PolicyFromCheckpoint(ckpt, absl::StrCat("checkpoint '", path, "'"));
  if (policy.ok() && raw != nullptr) *raw = std::move(ckpt);
  return policy;
}

}  // namespace dehp::diffusion
