// Curated --help for the service binaries (dehp-learner, dehp-actor): the
// usage text, then the program's flags in named groups, each with its
// default and its help wrapped to 100 columns, and exit code 0. absl's own
// --help lists every linked flag alphabetically and exits 1.
#ifndef DEHP_COMMON_FLAG_HELP_H_
#define DEHP_COMMON_FLAG_HELP_H_

#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "absl/flags/commandlineflag.h"
#include "absl/flags/reflection.h"
#include "absl/strings/match.h"
#include "absl/strings/str_split.h"

namespace dehp {

struct FlagGroup {
  const char* title;
  std::vector<const char*> flags;
};

// True, after printing the help, when argv holds --help, -h, --helpfull or
// -help. Flags defined in files whose path contains one of `files` and in no
// group are listed under "Other flags", so none goes missing.
inline bool MaybePrintHelp(int argc, char** argv, const std::string& usage,
                           const std::vector<FlagGroup>& groups,
                           const std::vector<std::string>& files) {
  bool wanted = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    wanted |= a == "--help" || a == "-h" || a == "--helpfull" || a == "-help";
  }
  if (!wanted) return false;
  const auto all = absl::GetAllFlags();
  auto print = [](const absl::CommandLineFlag& f) {
    std::printf("  --%s (default: %s)\n", std::string(f.Name()).c_str(),
                f.DefaultValue().empty() ? "\"\"" : f.DefaultValue().c_str());
    std::string line = "      ";
    for (absl::string_view w : absl::StrSplit(f.Help(), ' ', absl::SkipEmpty())) {
      if (line.size() + w.size() > 98) {
        line.pop_back();
        std::printf("%s\n", line.c_str());
        line = "      ";
      }
      line.append(w.data(), w.size());
      line += ' ';
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    std::printf("%s\n", line.c_str());
  };
  std::printf("%s\n", usage.c_str());
  std::set<std::string> shown;
  for (const FlagGroup& g : groups) {
    std::printf("\n%s:\n", g.title);
    for (const char* name : g.flags) {
      auto it = all.find(name);
      if (it == all.end()) continue;
      print(*it->second);
      shown.insert(name);
    }
  }
  bool header = false;
  std::vector<std::string> rest;
  for (const auto& [name, flag] : all) {
    if (shown.count(std::string(name)) > 0) continue;
    for (const std::string& f : files) {
      if (absl::StrContains(flag->Filename(), f)) {
        rest.emplace_back(name);
        break;
      }
    }
  }
  std::set<std::string> sorted(rest.begin(), rest.end());
  for (const std::string& name : sorted) {
    if (!header) std::printf("\nOther flags:\n");
    header = true;
    print(*all.at(name));
  }
  return true;
}

}  // namespace dehp

#endif  // DEHP_COMMON_FLAG_HELP_H_
