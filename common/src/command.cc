// The command registry of a program, its dispatch and the exit codes of failed calls.
#include "roar/common/command.h"

#include <algorithm>
#include <iostream>
#include <vector>

namespace roar::cli {

CommandRegistry& Commands() {
  static auto* commands = new CommandRegistry("command");
  return *commands;
}

CommandRegistrar::CommandRegistrar(std::string name, std::string summary, CommandFn run,
                                   std::string synopsis) {
  common::Registrar<Command>(Commands(), std::move(name), std::move(summary),
                             Command{run, std::move(synopsis)});
}

std::string CommandList(const CommandRegistry& commands) {
  // Summaries start in one column, unless a synopsis is too long for it.
  constexpr size_t kMaxColumn = 36;
  auto entries = commands.Entries();
  std::vector<std::string> heads;
  size_t column = 0;
  for (const auto& e : entries) {
    heads.push_back(e.value.synopsis.empty() ? e.name : e.name + " " + e.value.synopsis);
    if (heads.back().size() <= kMaxColumn) column = std::max(column, heads.back().size());
  }
  std::string out = "commands:\n";
  for (size_t i = 0; i < entries.size(); ++i) {
    const std::string& head = heads[i];
    out += "  " + head + std::string(head.size() < column ? column - head.size() + 2 : 2, ' ') +
           entries[i].summary + "\n";
  }
  return out;
}

int RunCommandLine(const Program& program, std::span<const std::string> args,
                   const CommandRegistry& commands) {
  // The program's own parser: its global options (each command parses them again) and
  // --help.
  ArgParser top(program.name, program.usage, program.summary);
  if (program.global_options) program.global_options(top);
  const std::string list = CommandList(commands);
  top.Epilog(program.epilog.empty() ? list : list + "\n" + program.epilog);

  size_t command = args.size();
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--") break;
    if (top.TakesValue(args[i])) {
      ++i;
      continue;
    }
    if (!args[i].starts_with("-")) {
      command = i;
      break;
    }
  }
  if (command == args.size() || (args[command] == "help" && !commands.Find("help").ok())) {
    std::vector<std::string> rest(args.begin(), args.end());
    bool asked = command < args.size();
    if (asked) rest.erase(rest.begin() + static_cast<std::ptrdiff_t>(command));
    auto parsed = top.Parse(rest);
    if (!parsed.ok()) {
      std::cerr << program.name << ": " << parsed.status().message() << "\n";
      return kExitUsage;
    }
    std::cout << top.Help();
    return asked || parsed->help ? kExitOk : kExitUsage;
  }
  auto found = commands.Find(args[command]);
  if (!found.ok()) {
    std::cerr << program.name << ": unknown command '" << args[command] << "'\n\n" << list << "\n";
    return kExitUsage;
  }
  std::vector<std::string> rest;
  for (size_t i = 0; i < args.size(); ++i) {
    if (i != command) rest.push_back(args[i]);
  }
  return (*found)->value.run(rest);
}

int RunCommandLine(const Program& program, int argc, char** argv) {
  std::vector<std::string> args(argv + (argc > 0 ? 1 : 0), argv + argc);
  return RunCommandLine(program, args);
}

int ExitCodeFor(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kOk:
      return kExitOk;
    case absl::StatusCode::kNotFound:
      return kExitNotFound;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kOutOfRange:
      return kExitUsage;
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kDeadlineExceeded:
    case absl::StatusCode::kInternal:
    case absl::StatusCode::kUnknown:
    case absl::StatusCode::kDataLoss:
      return kExitServer;
    default:
      return kExitFailure;
  }
}

int FailWith(std::string_view program, const absl::Status& status, int code) {
  std::cerr << program << ": " << status.message() << "\n";
  return code;
}

}  // namespace roar::cli
