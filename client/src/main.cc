// roar: the command-line client of the ROAR server. Each command registers itself in its own
// commands/*.cc.
#include "command_util.h"
#include "roar/common/command.h"

int main(int argc, char** argv) {
  roar::cli::Global global;
  return roar::cli::RunCommandLine(
      {.name = "roar",
       .usage = "[--server ADDR] [--json] COMMAND [ARGS...]",
       .summary = "Command-line client of the ROAR knowledge server.",
       .epilog = "Global options (--server, --json, --timeout-ms, --token-file, --tls-*) may also "
                 "follow\nthe command.\n"
                 "`roar COMMAND --help` describes one command.\n"
                 "Exit codes: 0 ok, 1 failure, 2 usage error or bad input, 3 not found,\n"
                 "4 server unreachable or failed.",
       .global_options = [&global](roar::cli::ArgParser& p) { AddGlobal(p, global); }},
      argc, argv);
}
