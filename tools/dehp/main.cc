// dehp: Dynamic Execution Horizon Prediction tools.
//
//   dehp <command> [--flags]     dehp help [command]
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "absl/flags/parse.h"
#include "absl/flags/reflection.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "tools/dehp/command.h"

namespace {

const dehp::cli::Command* const kCommands[] = {
    &dehp::cli::kDemoCommand,          &dehp::cli::kCollectCommand,
    &dehp::cli::kReplayCommand,        &dehp::cli::kPretrainCommand,
    &dehp::cli::kEvalCommand,          &dehp::cli::kSweepCommand,
    &dehp::cli::kTrainCommand,         &dehp::cli::kTrainLocalCommand,
    &dehp::cli::kStatusCommand,        &dehp::cli::kShutdownCommand,
    &dehp::cli::kBenchCommand,         &dehp::cli::kInspectCommand,
    &dehp::cli::kImportWeightsCommand, &dehp::cli::kExportWeightsCommand,
    &dehp::cli::kParityDumpCommand,
};

void PrintOverview(FILE* out) {
  std::fprintf(
      out,
      "dehp - Dynamic Execution Horizon Prediction: frozen diffusion chunk policy tools\n\n"
      "usage: dehp <command> [--flag=value ...]\n\ncommands:\n");
  for (const auto* c : kCommands) std::fprintf(out, "  %-15s %s\n", c->name, c->summary);
  std::fprintf(out, "\n`dehp help <command>` or `dehp <command> --help` explains one command.\n");
}

// The flags a command takes: every --name its usage text mentions.
std::set<std::string> CommandFlags(const dehp::cli::Command& c) {
  std::set<std::string> out;
  const std::string u = c.usage;
  for (size_t i = u.find("--"); i != std::string::npos; i = u.find("--", i + 2)) {
    size_t j = i + 2;
    while (j < u.size() && (std::islower(static_cast<unsigned char>(u[j])) ||
                            std::isdigit(static_cast<unsigned char>(u[j])) || u[j] == '_')) {
      ++j;
    }
    if (j > i + 2) out.insert(u.substr(i + 2, j - i - 2));
  }
  return out;
}

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> d(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) d[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t prev = d[0];
    d[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t cur = d[j];
      d[j] = std::min({d[j] + 1, d[j - 1] + 1, prev + (a[i - 1] == b[j - 1] ? 0 : 1)});
      prev = cur;
    }
  }
  return d[b.size()];
}

// Refuses flags the command does not take, before absl parses them (absl
// knows every flag of every command and would accept them silently).
bool CheckFlags(const dehp::cli::Command& c, int argc, char** argv) {
  const std::set<std::string> mine = CommandFlags(c);
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") break;
    if (a.size() < 2 || a[0] != '-') continue;
    std::string name = a.substr(a[1] == '-' ? 2 : 1);
    name = name.substr(0, name.find('='));
    if (name.empty() || mine.count(name) > 0) continue;
    if (name.rfind("no", 0) == 0 && mine.count(name.substr(2)) > 0) continue;  // --noflag
    if (absl::FindCommandLineFlag(name) != nullptr) {
      std::fprintf(stderr, "dehp %s: --%s is not a flag of this command (see `dehp %s --help`)\n",
                   c.name, name.c_str(), c.name);
      return false;
    }
    std::string best;
    size_t best_d = 3;
    for (const std::string& f : mine) {
      const size_t d = EditDistance(name, f);
      if (d < best_d) {
        best_d = d;
        best = f;
      }
    }
    std::fprintf(stderr, "dehp %s: unknown flag --%s%s (see `dehp %s --help`)\n", c.name,
                 name.c_str(),
                 best.empty() ? "" : absl::StrCat("; did you mean --", best, "?").c_str(), c.name);
    return false;
  }
  return true;
}

const dehp::cli::Command* Find(const char* name) {
  for (const auto* c : kCommands) {
    if (std::strcmp(c->name, name) == 0) return c;
  }
  return nullptr;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    PrintOverview(stdout);
    return argc < 2 ? 2 : 0;
  }
  if (std::strcmp(argv[1], "help") == 0) {
    if (argc < 3) {
      PrintOverview(stdout);
      return 0;
    }
    const auto* c = Find(argv[2]);
    if (c == nullptr) {
      std::fprintf(stderr, "dehp: unknown command '%s'\n\n", argv[2]);
      PrintOverview(stderr);
      return 2;
    }
    std::fputs(c->usage, stdout);
    return 0;
  }
  const auto* command = Find(argv[1]);
  if (command == nullptr) {
    std::fprintf(stderr, "dehp: unknown command '%s'\n\n", argv[1]);
    PrintOverview(stderr);
    return 2;
  }
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::fputs(command->usage, stdout);
      return 0;
    }
  }
  if (!CheckFlags(*command, argc, argv)) return 2;
  dehp::cli::MaybeReexecBench(argc, argv);
  absl::SetProgramUsageMessage(command->usage);
  // Flags follow the command: parse argv without argv[1] in front of them.
  std::vector<char*> rest = {argv[0]};
  for (int i = 2; i < argc; ++i) rest.push_back(argv[i]);
  std::vector<char*> positional =
      absl::ParseCommandLine(static_cast<int>(rest.size()), rest.data());
  std::vector<std::string> args = {command->name};
  for (size_t i = 1; i < positional.size(); ++i) args.push_back(positional[i]);
  const absl::Status s = command->run(args);
  if (!s.ok()) {
    std::fprintf(stderr, "dehp %s: %s\n", command->name, std::string(s.message()).c_str());
    // As tools/python/dehp_status.py: 2 when a learner could not be reached.
    return absl::IsUnavailable(s) || absl::IsDeadlineExceeded(s) ? 2 : 1;
  }
  return 0;
}
