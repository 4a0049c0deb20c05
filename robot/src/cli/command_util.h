// What the roar-robot commands share: parsing their arguments, reporting a failure with the
// right exit code, and loading a planning task (domain, problem, declared affordances).
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "roar/common/args.h"
#include "roar/planner/ast.h"
#include "roar/robot/substitution.h"

namespace roar::robot::cli {

// Parses `args` into `p`. Returns the exit code when the command ends now: usage error (the
// message printed after "`program`: "), or --help (the help printed); nullopt to go on.
std::optional<int> ParseOrExit(roar::cli::ArgParser& p, std::span<const std::string> args,
                               std::string_view program);

// Checks --min-score and --min-confidence (in [0, 1]); returns kExitUsage with the message
// printed when they are not, else nullopt.
std::optional<int> CheckThresholds(const SubstitutionOptions& options, std::string_view program);

// Prints "`program`: message" of `s` on stderr and returns `code`.
int FailWith(std::string_view program, const absl::Status& s, int code);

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
