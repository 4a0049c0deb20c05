// Argument parsing, failure reports and planning-task loading shared by the roar-robot commands.
#include "command_util.h"

#include <iostream>

#include "roar/common/status.h"
#include "roar/planner/parser.h"

namespace roar::robot::cli {

std::optional<int> ParseOrExit(roar::cli::ArgParser& p, std::span<const std::string> args,
                               std::string_view program) {
  auto parsed = p.Parse(args);
  if (!parsed.ok()) {
    std::cerr << program << ": " << parsed.status().message() << "\n";
    return roar::cli::kExitUsage;
  }
  if (parsed->help) {
    std::cout << p.Help();
    return roar::cli::kExitOk;
  }
  return std::nullopt;
}

std::optional<int> CheckThresholds(const SubstitutionOptions& options, std::string_view program) {
  if (options.min_score < 0 || options.min_score > 1 || options.min_confidence < 0 ||
      options.min_confidence > 1) {
    std::cerr << program << ": --min-score and --min-confidence are in [0, 1]\n";
    return roar::cli::kExitUsage;
  }
  return std::nullopt;
}

int FailWith(std::string_view program, const absl::Status& s, int code) {
  std::cerr << program << ": " << s.message() << "\n";
  return code;
}

int LoadExitCode(const absl::Status& s) {
  return s.code() == absl::StatusCode::kNotFound ? roar::cli::kExitNotFound : roar::cli::kExitUsage;
}

int ServerExitCode(const absl::Status& s) {
  auto code = s.code();
  if (code == absl::StatusCode::kUnavailable || code == absl::StatusCode::kDeadlineExceeded) {
    return roar::cli::kExitServer;
  }
  return code == absl::StatusCode::kFailedPrecondition ? roar::cli::kExitFailure
                                                       : roar::cli::kExitUsage;
}

absl::StatusOr<PlanningTask> LoadPlanningTask(const std::string& domain_path,
                                              const std::string& problem_path) {
  PlanningTask task;
  ROAR_ASSIGN_OR_RETURN(task.domain, planner::LoadDomain(domain_path));
  ROAR_ASSIGN_OR_RETURN(task.problem, planner::LoadProblem(problem_path, task.domain));
  ROAR_ASSIGN_OR_RETURN(task.affordances, DeclaredAffordances(domain_path, task.domain));
  return task;
}

}  // namespace roar::robot::cli
