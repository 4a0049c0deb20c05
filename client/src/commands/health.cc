// `roar health [SERVICE]`: whether the server serves (grpc.health.v1).
#include <iostream>

#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

int RunHealth(Args args) {
  Global g;
  std::string service;
  ArgParser p("roar health", "[SERVICE]",
              "Asks the server's grpc.health.v1 service whether it serves.");
  AddGlobal(p, g);
  p.Positional("SERVICE", &service, "service name (default: the whole server)", false);
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  auto status = MakeClient(g).Health(service);
  if (!status.ok()) return Fail(status.status());
  const char* name = roar::ServingStatusName(*status);
  if (g.json) {
    std::cout << "{\"server\":\"" << g.server << "\",\"status\":\"" << name << "\"}\n";
  } else {
    std::cout << g.server << ": " << name << "\n";
  }
  return *status == roar::ServingStatus::kServing ? roar::cli::kExitOk : roar::cli::kExitServer;
}

const CommandRegistrar kHealth("health", "whether the server serves (grpc.health.v1)", &RunHealth,
                               "[SERVICE]");

}  // namespace
}  // namespace roar::cli
