// roar-robot: planning, object substitution and execution for the robot. Each command
// registers itself in its own *_command.cc.
#include "roar/common/command.h"

int main(int argc, char** argv) {
  return roar::cli::RunCommandLine(
      {.name = "roar-robot",
       .summary = "Plans tasks from PDDL, substitutes missing objects with ROAR's help and\n"
                  "executes the plan on a (simulated) arm.",
       .epilog = "`roar-robot COMMAND --help` describes one command.\n"
                 "Exit codes: 0 ok, 1 failure (e.g. no plan), 2 usage error, 3 not found, 4 "
                 "server error."},
      argc, argv);
}
