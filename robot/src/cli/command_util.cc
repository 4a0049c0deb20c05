// Option groups, failure reports and planning-task loading shared by the roar-robot commands.
#include "command_util.h"

#include <chrono>
#include <cstdlib>
#include <iostream>

#include "roar/common/status.h"
#include "roar/exec/action_library.h"
#include "roar/planner/parser.h"

namespace roar::robot::cli {

ClientOptions ServerFlags::Client() const {
  return ClientOptions{.address = address, .deadline = std::chrono::milliseconds(timeout_ms)};
}

void AddServerOptions(roar::cli::ArgParser& p, ServerFlags* flags, std::string_view when) {
  p.Option("server", &flags->address, "ADDR", std::string(when) + "the ROAR server")
      .Option("timeout-ms", &flags->timeout_ms, "MS",
              std::string(when) + "deadline of each call to the server");
}

void AddSubstitutionOptions(roar::cli::ArgParser& p, SubstitutionOptions* options,
                            std::string_view when) {
  p.Option("min-score", &options->min_score, "X",
           std::string(when) + "an affordance holds with score >= X")
      .Option("min-confidence", &options->min_confidence, "X", "... and confidence >= X")
      .Flag("known-only", &options->known_only,
            std::string(when) + "only known facts, no inferred ones");
}

std::optional<int> CheckThresholds(const SubstitutionOptions& options, std::string_view program) {
  if (options.min_score < 0 || options.min_score > 1 || options.min_confidence < 0 ||
      options.min_confidence > 1) {
    std::cerr << program << ": --min-score and --min-confidence are in [0, 1]\n";
    return roar::cli::kExitUsage;
  }
  return std::nullopt;
}

SimulationDirs::SimulationDirs() : actions(exec::ActionLibraryDirFromEnv()) {
  if (const char* m = std::getenv("ROAR_MODEL_DIR")) models = m;
}

void AddSimulationOptions(roar::cli::ArgParser& p, SimulationDirs* dirs) {
  p.Option("actions", &dirs->actions, "DIR",
           "action library directory (*.action.json; default $ROAR_ACTION_LIBRARY_DIR, else "
           "the built-in library)")
      .Option("models", &dirs->models, "DIR",
              "simulation model directory (arm7.xml, objects.json; default $ROAR_MODEL_DIR, "
              "else the built-in models)");
}

void AddPushOption(roar::cli::ArgParser& p, std::string* push) {
  p.Option("push", push, "OBJ:FX,FY,FZ@T+D",
           "push an object with a force (N) from simulated second T for D seconds");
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
