// Parse, ground and search in one call.
#include "roar/planner/planner.h"

#include "roar/common/status.h"
#include "roar/planner/parser.h"

namespace roar::planner {
namespace {

absl::StatusOr<PlannerResult> SolveWithin(const Domain& domain, const Problem& problem,
                                          const PlannerOptions& options,
                                          const TerminationCondition& stop) {
  PlannerResult result;
  ROAR_ASSIGN_OR_RETURN(
      std::unique_ptr<SearchEngine> engine,
      MakeSearch(options.search, {options.heuristic, options.anytime_seconds, options.symmetry}));
  absl::StatusOr<Task> task = Ground(domain, problem, stop);
  if (!task.ok()) {
    if (task.status().code() != absl::StatusCode::kDeadlineExceeded) return task.status();
    result.status = stop.Check().value_or(SearchStatus::kTimeLimit);
    result.total_seconds = stop.ElapsedSeconds();
    return result;
  }
  result.grounding = task->stats;
  result.ground_seconds = task->stats.seconds;
  result.num_facts = task->num_facts();
  result.num_operators = static_cast<int>(task->operators.size());
  result.unit_cost = task->unit_cost;
  ROAR_ASSIGN_OR_RETURN(SearchResult found, engine->Search(*task, stop));
  result.status = found.status;
  result.search = found.stats;
  result.search_seconds = found.stats.seconds;
  if (found.status == SearchStatus::kSolved) {
    result.plan = PlanFromOperators(*task, found.plan);
    result.cost = found.cost;
  }
  result.total_seconds = stop.ElapsedSeconds();
  return result;
}

}  // namespace

absl::StatusOr<PlannerResult> Solve(const Domain& domain, const Problem& problem,
                                    const PlannerOptions& options) {
  TerminationCondition stop(options.limits, options.stop);
  return SolveWithin(domain, problem, options, stop);
}

absl::StatusOr<PlannerResult> SolveFiles(const std::string& domain_path,
                                         const std::string& problem_path,
                                         const PlannerOptions& options) {
  TerminationCondition stop(options.limits, options.stop);
  ROAR_ASSIGN_OR_RETURN(Domain domain, LoadDomain(domain_path));
  ROAR_ASSIGN_OR_RETURN(Problem problem, LoadProblem(problem_path, domain));
  double parsed = stop.ElapsedSeconds();
  ROAR_ASSIGN_OR_RETURN(PlannerResult result, SolveWithin(domain, problem, options, stop));
  result.parse_seconds = parsed;
  return result;
}

}  // namespace roar::planner
