#include "tools/dehp/head_file.h"

#include "absl/strings/str_cat.h"
#include "common/checkpoint.h"
#include "common/diffusion/policy_checkpoint.h"

namespace dehp::cli {

absl::StatusOr<std::unique_ptr<HeadFile>> LoadHeadFile(const std::string& path,
                                                       const actor::TaskSpec& spec) {
  auto f = std::make_unique<HeadFile>();
  absl::Status s = ReadCheckpoint(path, &f->checkpoint);
  if (!s.ok()) return s;
  const v1::LearnerCheckpoint& c = f->checkpoint;
  if (c.obs_dim() != spec.obs_dim || c.action_dim() != spec.action_dim ||
      c.horizon() != spec.horizon) {
    return absl::FailedPreconditionError(
        absl::StrCat("head '", path, "' is for obs/action/H ", c.obs_dim(), "/", c.action_dim(),
                     "/", c.horizon(), " but task ", spec.name, " has ", spec.obs_dim, "/",
                     spec.action_dim, "/", spec.horizon));
  }
  auto head = ExecutionHorizonHead<float>::Create(c.obs_dim(), c.horizon() * c.action_dim(),
                                                  c.horizon(), c.head_config());
  if (!head.ok()) return head.status();
  s = diffusion::ImportTensors(c.head(), (*head)->parameters(), absl::StrCat("head '", path, "'"));
  if (!s.ok()) return s;
  f->head = std::move(*head);
  return f;
}

}  // namespace dehp::cli
