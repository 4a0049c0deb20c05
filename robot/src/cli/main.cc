// roar-robot: planning, object substitution and execution for the robot.
#include <algorithm>
#include <iostream>
#include <map>

#include "command.h"
#include "roar/common/args.h"

namespace roar::robot::cli {
namespace {

std::map<std::string, Command>& Registry() {
  static std::map<std::string, Command> registry;
  return registry;
}

}  // namespace

CommandRegistrar::CommandRegistrar(Command command) {
  Registry().emplace(command.name, std::move(command));
}

std::vector<Command> RegisteredCommands() {
  std::vector<Command> out;
  for (const auto& [name, c] : Registry()) out.push_back(c);
  return out;
}

}  // namespace roar::robot::cli

int main(int argc, char** argv) {
  using roar::robot::cli::RegisteredCommands;
  std::vector<std::string> args(argv + 1, argv + argc);
  auto commands = RegisteredCommands();
  std::string list = "commands:\n";
  for (const auto& c : commands) {
    list += "  " + c.name + std::string(c.name.size() < 14 ? 14 - c.name.size() : 1, ' ') +
            c.summary + "\n";
  }
  list +=
      "\n`roar-robot COMMAND --help` describes one command.\n"
      "Exit codes: 0 ok, 1 failure (e.g. no plan), 2 usage error, 3 not found, 4 server error.";
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << "usage: roar-robot COMMAND [ARGS...]\n\n"
                 "Plans tasks from PDDL, substitutes missing objects with ROAR's help and\n"
                 "executes the plan on a (simulated) arm.\n\n"
              << list << "\n";
    return args.empty() ? roar::cli::kExitUsage : roar::cli::kExitOk;
  }
  auto it = std::find_if(commands.begin(), commands.end(),
                         [&](const auto& c) { return c.name == args[0]; });
  if (it == commands.end()) {
    std::cerr << "roar-robot: unknown command '" << args[0] << "'\n\n" << list << "\n";
    return roar::cli::kExitUsage;
  }
  return it->run(std::span<const std::string>(args).subspan(1));
}
