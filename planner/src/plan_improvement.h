// Making a found plan cheaper without a new search from scratch: action
// elimination (drop an action and every later one that no longer applies,
// keep the result if it still reaches the goal; Fink and Yang 1992) and plan
// neighbourhood graph search (PNGS, Nakhost and Mueller 2010: the cheapest
// plan through the states within d steps of the plan's own states, d
// doubling while nothing cheaper turns up).
#pragma once

#include <cstdint>
#include <vector>

#include "roar/planner/limits.h"
#include "search_common.h"

namespace roar::planner {

// Bounds of one improvement run.
struct PlanImprovementLimits {
  // Stop once `clock` passes this many seconds.
  double give_up_at = 0;
  // The largest neighbourhood (states stored at once) PNGS builds.
  int64_t max_states = 2'000'000;
  // Expansions made before (by the search): each state a neighbourhood
  // stores counts as one more against the termination condition's budget.
  int64_t expansions_before = 0;
};

// What one improvement run did.
struct PlanImprovementStatistics {
  int64_t states = 0;      // states stored by the neighbourhoods, summed
  int eliminations = 0;    // cheaper plans from action elimination (shorter
                           // ones of equal cost, zero-cost actions dropped, not counted)
  int neighbourhoods = 0;  // cheaper plans from PNGS
  int max_distance = 0;    // the largest d explored
  // Whether a neighbourhood held every reachable state without a cheaper
  // plan: the returned plan is then optimal.
  bool proved_optimal = false;
};

// Returns `plan` made as cheap as the limits allow (never costlier; the same
// plan when nothing cheaper is found). `plan` must be valid for the task,
// and the task must have no artificial operators (they are left out of
// plans, so a plan alone does not reach an artificial goal). Sets *cost to
// the returned plan's cost. Ends early when `stop` fires.
std::vector<int> ImprovePlan(const Task& task, const SuccessorGenerator& successors,
                             std::vector<int> plan, const TerminationCondition& stop,
                             const TerminationCondition& clock, const PlanImprovementLimits& limits,
                             int64_t* cost, PlanImprovementStatistics* stats);

}  // namespace roar::planner
