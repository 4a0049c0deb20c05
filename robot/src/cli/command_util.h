// What the roar-robot commands share: the option groups several commands take, reporting a
// failure with the right exit code, and loading a planning task (domain, problem, declared
// affordances).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/common/command.h"
#include "roar/planner/ast.h"
#include "roar/robot/substitution.h"

namespace roar::robot::cli {

using roar::cli::FailWith;

// --server and --timeout-ms: the ROAR server a command asks.
struct ServerFlags {
  std::string address = "127.0.0.1:50051";
  int64_t timeout_ms = 5000;
  // The client options of these flags: the address, and the deadline of each call.
  ClientOptions Client() const;
};

// Adds --server and --timeout-ms; `when` starts their help (e.g. "with --scene: ").
void AddServerOptions(roar::cli::ArgParser& p, ServerFlags* flags, std::string_view when = "");

// Adds --min-score, --min-confidence and --known-only (which affordances hold); `when`
// starts their help.
void AddSubstitutionOptions(roar::cli::ArgParser& p, SubstitutionOptions* options,
                            std::string_view when = "");

// Checks --min-score and --min-confidence (in [0, 1]); returns kExitUsage with the message
// printed when they are not, else nullopt.
std::optional<int> CheckThresholds(const SubstitutionOptions& options, std::string_view program);

// --actions and --models: where the action library and the simulation models are read from.
struct SimulationDirs {
  // Default $ROAR_ACTION_LIBRARY_DIR, else "" (the built-in library).
  std::string actions;
  // Default $ROAR_MODEL_DIR, else "" (the built-in models).
  std::string models;
  SimulationDirs();
};

// Adds --actions and --models.
void AddSimulationOptions(roar::cli::ArgParser& p, SimulationDirs* dirs);

// Adds --push OBJECT:FX,FY,FZ@START+DURATION (parsed by ParsePush).
void AddPushOption(roar::cli::ArgParser& p, std::string* push);

// Exit code of a failed load of an input file: not found (kExitNotFound) or bad input
// (kExitUsage).
int LoadExitCode(const absl::Status& s);

// Exit code of a failed call to the ROAR server: unreachable or too slow (kExitServer), a
// precondition failed (kExitFailure), anything else bad input (kExitUsage).
int ServerExitCode(const absl::Status& s);

// A planning task as the commands read it.
struct PlanningTask {
  planner::Domain domain;
  planner::Problem problem;
  // The affordance predicates the domain declares ("; roar:affordances").
  std::vector<std::string> affordances;
};

// Loads the domain, the problem and the domain's declared affordances, in that order; the
// first failure is returned as it is.
absl::StatusOr<PlanningTask> LoadPlanningTask(const std::string& domain_path,
                                              const std::string& problem_path);

}  // namespace roar::robot::cli
