// The table `dehp train` ends with: every fixed h of --compare_hs and the
// trained head (OUT/run/head.ckpt) on held-out evaluation seeds, the same
// episodes per seed, printed and written to OUT/comparison.txt and .json.
#ifndef DEHP_TOOLS_DEHP_TRAIN_COMPARISON_H_
#define DEHP_TOOLS_DEHP_TRAIN_COMPARISON_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "actor/run_setup.h"
#include "tools/dehp/evaluate.h"

namespace dehp::cli {

absl::Status RunComparison(const actor::TaskAndPolicy& loaded, const std::string& out,
                           const std::vector<int>& compare_hs, const EvalOptions& eo);

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_TRAIN_COMPARISON_H_
