// The plan validator: applies a plan to a problem's initial state with the
// lifted PDDL semantics (independent of grounding and search) and names the
// first step and precondition that fail.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "roar/planner/ast.h"
#include "roar/planner/plan.h"

namespace roar::planner {

// The verdict on a plan.
struct ValidationResult {
  // Every step was applicable and the goal holds at the end.
  bool valid = false;
  // 0-based index of the first step that fails, or -1 (all steps applied).
  int failed_step = -1;
  // The first unsatisfied condition, ground, e.g. `(clear b)` or
  // `(not (holding a))`; for a goal failure the first unsatisfied goal part.
  std::string failed_condition;
  // One line for people: "step 3 (stack a b): precondition (clear b) is false".
  std::string message;
  // Plan cost: the sum of action costs when the problem minimises
  // total-cost, else the number of steps (of the applied prefix if invalid).
  int64_t cost = 0;
  // The atoms true after the applied steps.
  std::vector<GroundAtom> final_state;
};

// Validates `plan` for `problem` (of `domain`). Unknown actions or objects,
// wrong arities or types are failures of the step, not errors.
ValidationResult ValidatePlan(const Domain& domain, const Problem& problem,
                              const std::vector<PlanStep>& plan);

}  // namespace roar::planner
