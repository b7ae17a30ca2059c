#include "common/metrics_file.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "absl/strings/str_format.h"
#include "common/file_io.h"

namespace dehp {

absl::Status TruncateMetricsFile(const std::string& path, int64_t last, bool csv) {
  std::ifstream in(path);
  if (!in) return absl::OkStatus();
  std::string line, kept;
  bool header = csv;
  while (std::getline(in, line)) {
    if (header) {
      kept += line + "\n";
      header = false;
      continue;
    }
    long long it = -1;
    if (csv) {
      it = std::atoll(line.c_str());
    } else {
      constexpr char kKey[] = "\"iteration\": ";
      const size_t p = line.find(kKey);
      if (p != std::string::npos) it = std::atoll(line.c_str() + p + sizeof(kKey) - 1);
    }
    if (it >= 0 && it <= last) kept += line + "\n";
  }
  in.close();
  return WriteFileAtomic(path, kept);
}

std::string JsonNumber(double v, int decimals) {
  if (!std::isfinite(v)) return "null";
  return absl::StrFormat("%.*f", decimals, v);
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace dehp
