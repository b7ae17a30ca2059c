#include "tools/dehp/head_file.h"

#include "absl/strings/str_cat.h"
#include "common/dehp/head_checkpoint.h"

namespace dehp::cli {

absl::StatusOr<std::unique_ptr<HeadFile>> LoadHeadFile(const std::string& path,
                                                       const actor::TaskSpec& spec) {
  auto f = std::make_unique<HeadFile>();
  absl::StatusOr<std::unique_ptr<ExecutionHorizonHead<float>>> head =
      ReadHeadCheckpoint(path, spec, spec.name, &f->checkpoint);
  if (!head.ok()) return head.status();
  f->head = std::move(*head);
  return f;
}

}  // namespace dehp::cli
