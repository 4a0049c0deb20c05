// roar: the command-line client of the ROAR server.
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "roar/client/client.h"
#include "roar/common/args.h"

namespace {

struct Global {
  std::string server = "127.0.0.1:50051";
  bool json = false;
  int64_t timeout_ms = 5000;
};

int ExitFor(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kOk:
      return roar::cli::kExitOk;
    case absl::StatusCode::kNotFound:
      return roar::cli::kExitNotFound;
    case absl::StatusCode::kInvalidArgument:
      return roar::cli::kExitUsage;
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kDeadlineExceeded:
    case absl::StatusCode::kInternal:
    case absl::StatusCode::kUnknown:
      return roar::cli::kExitServer;
    default:
      return roar::cli::kExitFailure;
  }
}

int Fail(const absl::Status& status) {
  std::cerr << "roar: " << status.message() << "\n";
  return ExitFor(status);
}

void AddGlobal(roar::cli::ArgParser& p, Global& g) {
  p.Option("server", &g.server, "ADDR", "ROAR server address (host:port)")
      .Flag("json", &g.json, "print JSON for scripts instead of tables")
      .Option("timeout-ms", &g.timeout_ms, "MS", "deadline of each call");
}

roar::Client MakeClient(const Global& g) {
  roar::ClientOptions options;
  options.address = g.server;
  options.deadline = std::chrono::milliseconds(g.timeout_ms);
  return roar::Client(options);
}

int CmdHealth(Global& g, std::span<const std::string> args) {
  std::string service;
  roar::cli::ArgParser p("roar health", "[--server ADDR] [--json] [SERVICE]",
                         "Asks the server's grpc.health.v1 service whether it is serving.");
  AddGlobal(p, g);
  p.Positional("SERVICE", &service, "service name (default: the whole server)", false);
  auto parsed = p.Parse(args);
  if (!parsed.ok()) return Fail(parsed.status());
  if (parsed->help) {
    std::cout << p.Help();
    return roar::cli::kExitOk;
  }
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

constexpr const char* kCommands =
    "commands:\n"
    "  health [SERVICE]        whether the server is serving (grpc.health.v1)\n"
    "\n"
    "Global options may also follow the command. `roar COMMAND --help` describes one command.\n"
    "Exit codes: 0 ok, 1 failure, 2 usage error, 3 not found, 4 server unreachable or failed.";

}  // namespace

int main(int argc, char** argv) {
  Global g;
  std::vector<std::string> all(argv + 1, argv + argc);
  // The command is the first argument that is neither an option nor the
  // value of a global option.
  size_t cmd_index = all.size();
  for (size_t i = 0; i < all.size(); ++i) {
    const std::string& a = all[i];
    if (a == "--server" || a == "--timeout-ms") {
      ++i;
      continue;
    }
    if (!a.starts_with("-")) {
      cmd_index = i;
      break;
    }
  }
  std::map<std::string, int (*)(Global&, std::span<const std::string>)> commands = {
      {"health", CmdHealth},
  };
  if (cmd_index == all.size()) {
    roar::cli::ArgParser p("roar", "[--server ADDR] [--json] COMMAND [ARGS...]",
                           "Command-line client of the ROAR knowledge server.");
    AddGlobal(p, g);
    p.Epilog(kCommands);
    auto parsed = p.Parse(all);
    if (!parsed.ok()) return Fail(parsed.status());
    std::cout << p.Help();
    return parsed->help ? roar::cli::kExitOk : roar::cli::kExitUsage;
  }
  auto it = commands.find(all[cmd_index]);
  if (it == commands.end()) {
    std::cerr << "roar: unknown command '" << all[cmd_index] << "'\n\n" << kCommands << "\n";
    return roar::cli::kExitUsage;
  }
  std::vector<std::string> rest;
  for (size_t i = 0; i < all.size(); ++i) {
    if (i != cmd_index) rest.push_back(all[i]);
  }
  return it->second(g, rest);
}
