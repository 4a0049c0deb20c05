// Programs made of commands (`roar health`, `roar-robot plan`, `roar-learn eval`): each command
// registers itself in its own .cc; RunCommandLine finds it, lists the commands, answers --help
// and rejects what it does not know, the same way in every program.
#pragma once

#include <functional>
#include <span>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "roar/common/args.h"
#include "roar/common/registry.h"

namespace roar::cli {

// Runs a command on its arguments (without the command name); returns the exit code
// (kExit*).
using CommandFn = int (*)(std::span<const std::string> args);

// What a program registers per command; the registry holds its name and one-line summary.
struct Command {
  CommandFn run = nullptr;
  // The arguments shown after the name in the command list, e.g. "OBJECT [--known-only]";
  // may be empty.
  std::string synopsis;
};

using CommandRegistry = common::Registry<Command>;

// The commands of this program. Commands are compiled into their program (not into a
// library), so each program's registry holds its own commands only.
CommandRegistry& Commands();

// Registers a command of this program at static-initialisation time, in its own .cc:
//   const CommandRegistrar kPlan("plan", "plan with the built-in PDDL planner", &RunPlan);
// A name registered twice aborts the program at start.
class CommandRegistrar {
 public:
  CommandRegistrar(std::string name, std::string summary, CommandFn run, std::string synopsis = "");
};

// A program made of commands.
struct Program {
  // Its name, e.g. "roar-robot"; errors start with "NAME: ".
  std::string name = "";
  // The synopsis after the name in --help (default "COMMAND [ARGS...]").
  std::string usage = "COMMAND [ARGS...]";
  // What the program does, for --help.
  std::string summary = "";
  // Text after the command list in --help (how to get a command's help, exit codes).
  std::string epilog = "";
  // Declares the options every command accepts (roar's --server, --json, ...); they may
  // come before the command too, and are listed in the program's --help. Empty: none.
  std::function<void(ArgParser&)> global_options = nullptr;
};

// "commands:\n  NAME SYNOPSIS   SUMMARY\n..." for --help, sorted by name.
std::string CommandList(const CommandRegistry& commands);

// Runs the command named on the command line: the first argument that is neither an
// option nor the value of a global option. With no command, prints the program's --help on
// stdout and gives kExitUsage (kExitOk when --help, -h or `help` was asked for); a wrong
// global option prints "PROGRAM: error" on stderr and gives kExitUsage; an unknown command
// prints "PROGRAM: unknown command 'NAME'" and the command list on stderr and gives
// kExitUsage. Otherwise the command runs on every other argument and its exit code is
// returned.
int RunCommandLine(const Program& program, std::span<const std::string> args,
                   const CommandRegistry& commands = Commands());
int RunCommandLine(const Program& program, int argc, char** argv);

// Exit code of a failed call, the same in every program that talks to the server: not
// found kExitNotFound, bad input kExitUsage, server or transport failure kExitServer,
// anything else kExitFailure (kExitOk for OK).
int ExitCodeFor(const absl::Status& status);

// Prints "PROGRAM: MESSAGE" of `status` on stderr and returns `code`.
int FailWith(std::string_view program, const absl::Status& status, int code);

}  // namespace roar::cli
