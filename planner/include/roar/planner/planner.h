// The planner in one call: parse (optionally), ground, search, and the plan
// as named steps, with the time of each phase.
//
// Typical use (object substitution, paper Alg. 1):
//   ROAR_ASSIGN_OR_RETURN(Domain d, LoadDomain("salad-domain.pddl"));
//   ROAR_ASSIGN_OR_RETURN(Problem p, LoadProblem("salad.pddl", d));
//   ROAR_RETURN_IF_ERROR(AddInitialAtom(d, &p, "cutwith", {"knife"}));  // from ROAR
//   ROAR_ASSIGN_OR_RETURN(PlannerResult r, Solve(d, p, {.limits = {.time_seconds = 10}}));
//   if (r.status != SearchStatus::kSolved) ...;                          // no plan
//   for (const std::string& o : ObjectsInPlan(r.plan)) ...;               // missing in the scene?
//   auto needs = RequirementsOf(d, r.plan, "knife");   // e.g. (cutwith knife) at step 2
//   ReplaceObject(&r.plan, "knife", "cleaver");        // after AddObject/AddInitialAtom
//   ValidationResult v = ValidatePlan(d, p, r.plan);   // v.valid, or v.message
#pragma once

#include <cstdint>
#include <stop_token>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/planner/ast.h"
#include "roar/planner/limits.h"
#include "roar/planner/plan.h"
#include "roar/planner/search.h"
#include "roar/planner/task.h"

namespace roar::planner {

// How to plan.
struct PlannerOptions {
  // A registered search algorithm ("gbfs-ff", "astar", ...).
  std::string search = "gbfs-ff";
  // A registered heuristic; empty means the algorithm's default.
  std::string heuristic;
  // Anytime searches ("lama"): seconds spent improving the first plan.
  double anytime_seconds = 10;
  // Search states up to swaps of interchangeable objects (SearchOptions::symmetry).
  bool symmetry = true;
  // Time (for grounding and search together), expansions, memory.
  Limits limits;
  // Asks a running planner to stop (status kStopped).
  std::stop_token stop;
};

// What planning produced.
struct PlannerResult {
  SearchStatus status = SearchStatus::kUnsolvable;
  std::vector<PlanStep> plan;  // when solved
  int64_t cost = 0;            // action costs, or the length for unit-cost tasks
  bool unit_cost = true;
  int num_facts = 0;
  int num_operators = 0;
  GroundingStatistics grounding;
  SearchStatistics search;
  double parse_seconds = 0;
  double ground_seconds = 0;
  double search_seconds = 0;
  double total_seconds = 0;
};

// Plans for a parsed problem. A time limit hit during grounding is a result
// (kTimeLimit), not an error; errors are bad options or ungroundable input.
absl::StatusOr<PlannerResult> Solve(const Domain& domain, const Problem& problem,
                                    const PlannerOptions& options = {});

// Reads both files, then Solve; parse time is included in the result.
absl::StatusOr<PlannerResult> SolveFiles(const std::string& domain_path,
                                         const std::string& problem_path,
                                         const PlannerOptions& options = {});

}  // namespace roar::planner
