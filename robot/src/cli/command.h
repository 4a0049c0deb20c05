// Subcommands of roar-robot. Each command registers itself in its own .cc,
// which is compiled into the roar-robot program (not into a library, so the
// registration is never dropped by the linker).
#pragma once

#include <span>
#include <string>
#include <vector>

namespace roar::robot::cli {

// One `roar-robot NAME ...` command.
struct Command {
  // Name on the command line, e.g. "plan".
  std::string name;
  // One line for the command list of `roar-robot --help`.
  std::string summary;
  // Runs the command on its arguments (without the command name); returns
  // the process exit code (roar::cli::kExit*).
  int (*run)(std::span<const std::string> args);
};

// Adds a command to the registry at static-initialisation time:
//   static const CommandRegistrar kPlan({"plan", "...", &RunPlan});
class CommandRegistrar {
 public:
  explicit CommandRegistrar(Command command);
};

// Every registered command, ordered by name.
std::vector<Command> RegisteredCommands();

}  // namespace roar::robot::cli
