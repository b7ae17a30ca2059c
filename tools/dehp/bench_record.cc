#include "tools/dehp/bench_record.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "common/file_io.h"
#include "common/metrics_file.h"
#include "dehp_build_info.h"  // DEHP_BUILD_COMMIT, generated (cmake/build_info.cmake)

namespace dehp::cli {
namespace {

std::string LoadAverage() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  if (!(f >> a >> b >> c)) return "";
  return absl::StrCat(a, " ", b, " ", c);
}

// model name and the SIMD flags that pick our kernels.
void Cpu(std::string* model, std::vector<std::string>* flags) {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line)) {
    if (model->empty() && line.rfind("model name", 0) == 0) {
      *model = std::string(absl::StripAsciiWhitespace(line.substr(line.find(':') + 1)));
    }
    if (flags->empty() && line.rfind("flags", 0) == 0) {
      std::istringstream in(line.substr(line.find(':') + 1));
      std::string fl;
      while (in >> fl) {
        if (fl == "avx2" || fl == "fma" || fl == "avx512f" || fl == "avx512bw" ||
            fl == "avx512vl" || fl == "avx512_vnni" || fl == "sse4_2") {
          flags->push_back(fl);
        }
      }
    }
  }
}

}  // namespace

BenchRecord& BenchRecord::Get() {
  static BenchRecord* r = new BenchRecord();
  return *r;
}

void BenchRecord::Begin(const std::string& command) {
  // The whole command line, flags included, when /proc has it.
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  std::string line((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  for (char& c : line) {
    if (c == '\0') c = ' ';
  }
  line = std::string(absl::StripAsciiWhitespace(line));
  command_ = line.empty() ? command : line;
  load_before_ = LoadAverage();
  start_unix_ = absl::ToDoubleSeconds(absl::Now() - absl::UnixEpoch());
  figures_.clear();
}

void BenchRecord::Add(const std::string& name, double value, const std::string& unit) {
  figures_.push_back({name, value, unit});
}

absl::Status BenchRecord::Write(const std::string& path) const {
  std::string model;
  std::vector<std::string> flags;
  Cpu(&model, &flags);
  std::vector<std::string> quoted;
  for (const std::string& f : flags) quoted.push_back(JsonString(f));
  std::string json = absl::StrCat(
      "{\n  \"command\": ", JsonString(command_), ",\n  \"cpu_model\": ", JsonString(model),
      ",\n  \"cpu_flags\": [", absl::StrJoin(quoted, ", "),
      "],\n  \"cores\": ", std::thread::hardware_concurrency(),
      ",\n  \"load_before\": ", JsonString(load_before_),
      ",\n  \"load_after\": ", JsonString(LoadAverage()),
      // The commit the binary was built from (with "-dirty" for uncommitted
      // changes then), not the tree's commit now: a record made with an older
      // binary names that binary's commit.
      ",\n  \"git_commit\": ", JsonString(DEHP_BUILD_COMMIT),
      ",\n  \"start_unix\": ", absl::StrFormat("%.0f", start_unix_), ",\n  \"figures\": [\n");
  for (size_t i = 0; i < figures_.size(); ++i) {
    const Figure& f = figures_[i];
    absl::StrAppend(
        &json, "    {\"name\": ", JsonString(f.name),
        ", \"value\": ", std::isfinite(f.value) ? absl::StrFormat("%.6g", f.value) : "null",
        ", \"unit\": ", JsonString(f.unit), "}", i + 1 < figures_.size() ? ",\n" : "\n");
  }
  json += "  ]\n}\n";
  return WriteFileAtomic(path, json);
}

}  // namespace dehp::cli
