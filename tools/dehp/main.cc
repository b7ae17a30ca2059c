// dehp: Dynamic Execution Horizon Prediction tools.
//
//   dehp <command> [--flags]     dehp help [command]
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "tools/dehp/command.h"

namespace {

const dehp::cli::Command* const kCommands[] = {
    &dehp::cli::kDemoCommand,          &dehp::cli::kCollectCommand,
    &dehp::cli::kPretrainCommand,      &dehp::cli::kEvalCommand,
    &dehp::cli::kSweepCommand,         &dehp::cli::kTrainCommand,
    &dehp::cli::kTrainLocalCommand,    &dehp::cli::kStatusCommand,
    &dehp::cli::kShutdownCommand,      &dehp::cli::kBenchCommand,
    &dehp::cli::kInspectCommand,       &dehp::cli::kImportWeightsCommand,
    &dehp::cli::kExportWeightsCommand, &dehp::cli::kParityDumpCommand,
};

void PrintOverview(FILE* out) {
  std::fprintf(
      out,
      "dehp - Dynamic Execution Horizon Prediction: frozen diffusion chunk policy tools\n\n"
      "usage: dehp <command> [--flag=value ...]\n\ncommands:\n");
  for (const auto* c : kCommands) std::fprintf(out, "  %-15s %s\n", c->name, c->summary);
  std::fprintf(out, "\n`dehp help <command>` or `dehp <command> --help` explains one command.\n");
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
    return 1;
  }
  return 0;
}
