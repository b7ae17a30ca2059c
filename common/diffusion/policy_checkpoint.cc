#include "common/diffusion/policy_checkpoint.h"

#include <cmath>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/checkpoint.h"

namespace dehp::diffusion {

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
