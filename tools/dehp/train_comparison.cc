#include "tools/dehp/train_comparison.h"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/file_io.h"
#include "tools/dehp/head_file.h"

namespace dehp::cli {
namespace fs = std::filesystem;

absl::Status RunComparison(const actor::TaskAndPolicy& loaded, const std::string& out,
                           const std::vector<int>& compare_hs, const EvalOptions& eo) {
  const actor::TaskSpec& spec = loaded.task->spec();
  const std::string head_path = (fs::path(out) / "run" / "head.ckpt").string();
  absl::StatusOr<std::unique_ptr<HeadFile>> head = LoadHeadFile(head_path, spec);
  if (!head.ok()) return head.status();
  std::printf("train: evaluating on held-out seeds (%d episodes x %d seeds each, noise %g)\n",
              eo.episodes, eo.seeds, loaded.task->config().action_noise());
  std::fflush(stdout);
  struct Row {
    std::string name;
    EvalResult r;
  };
  std::vector<Row> rows;
  for (int h : compare_hs) {
    rows.push_back({absl::StrCat("fixed h = ", h),
                    Evaluate(
                        *loaded.task, *loaded.policy,
                        [h] { return std::make_unique<actor::FixedHorizon>(h); }, eo)});
  }
  const ExecutionHorizonHead<float>* hp = (*head)->head.get();
  rows.push_back(
      {"DEHP head", Evaluate(
                        *loaded.task, *loaded.policy,
                        [hp] { return std::make_unique<actor::HeadHorizon>(hp, false); }, eo)});
  size_t best = 0;
  for (size_t i = 0; i + 1 < rows.size(); ++i) {
    // Ties (e.g. all 0% on a hard task) go to the row with more stage progress.
    auto progress = [](const EvalResult& r) {
      double p = 0;
      for (double m : r.stage_mean) p += m;
      return p;
    };
    if (rows[i].r.success_mean > rows[best].r.success_mean ||
        (rows[i].r.success_mean == rows[best].r.success_mean &&
         progress(rows[i].r) > progress(rows[best].r))) {
      best = i;
    }
  }
  // Multi-stage tasks also get one column per stage (fraction of episodes
  // that completed it).
  const int stages = spec.num_stages > 1 ? spec.num_stages : 0;
  std::string table = absl::StrFormat("%-14s %16s", "", "success");
  for (int k = 0; k < stages; ++k) {
    absl::StrAppendFormat(&table, " %8s", absl::StrCat("stage", k + 1));
  }
  absl::StrAppendFormat(&table, " %8s %14s %8s\n", "mean h", "calls/episode", "length");
  for (size_t i = 0; i < rows.size(); ++i) {
    const EvalResult& r = rows[i].r;
    absl::StrAppendFormat(&table, "%-14s %8.1f ± %4.1f%%", rows[i].name, 100 * r.success_mean,
                          100 * r.success_std);
    for (int k = 0; k < stages; ++k) {
      absl::StrAppendFormat(&table, " %7.1f%%",
                            k < static_cast<int>(r.stage_mean.size()) ? 100 * r.stage_mean[k] : 0);
    }
    absl::StrAppendFormat(&table, " %8.2f %14.1f %8.1f%s\n", r.executed_h_mean, r.calls_mean,
                          r.length_mean, i == best ? "   <- best fixed h" : "");
  }
  std::printf("\n%s\n", table.c_str());
  std::string json = absl::StrFormat("{\"episodes\": %d, \"seeds\": %d, \"noise\": %g, \"rows\": [",
                                     eo.episodes, eo.seeds, loaded.task->config().action_noise());
  for (size_t i = 0; i < rows.size(); ++i) {
    absl::StrAppend(&json, i ? ", " : "", "{\"name\": \"", rows[i].name,
                    "\", \"result\": ", rows[i].r.Json(), "}");
  }
  absl::StrAppend(&json, "]}\n");
  absl::Status s = WriteFileAtomic((fs::path(out) / "comparison.json").string(), json);
  if (!s.ok()) return s;
  s = WriteFileAtomic((fs::path(out) / "comparison.txt").string(), table);
  if (!s.ok()) return s;
  std::printf("train: table in %s/comparison.txt and comparison.json\n", out.c_str());
  return absl::OkStatus();
}

}  // namespace dehp::cli
