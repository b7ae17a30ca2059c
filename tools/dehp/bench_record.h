// A machine-readable record of one `dehp bench` run (issue 17, item 5):
// the CPU (model, SIMD flags, cores), the load average before and after, the
// git commit of the source tree, and every figure the bench printed, by
// name. `--record=FILE` writes it as JSON; tools/bench/compare.py prints the
// ratios between two records.
#ifndef DEHP_TOOLS_DEHP_BENCH_RECORD_H_
#define DEHP_TOOLS_DEHP_BENCH_RECORD_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"

namespace dehp::cli {

class BenchRecord {
 public:
  static BenchRecord& Get();

  // Starts the record: the command line and the load average now.
  void Begin(const std::string& command);
  // One figure, e.g. Add("policy/policy_512x3/batch16/ours_chunks_per_s", 812.5, "chunks/s").
  void Add(const std::string& name, double value, const std::string& unit);
  // Writes the JSON to `path` (atomically) with the load average now.
  absl::Status Write(const std::string& path) const;

 private:
  struct Figure {
    std::string name;
    double value;
    std::string unit;
  };
  std::string command_;
  std::string load_before_;
  double start_unix_ = 0;
  std::vector<Figure> figures_;
};

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_BENCH_RECORD_H_
