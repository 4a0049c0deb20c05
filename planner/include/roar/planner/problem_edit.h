// Editing problems and plans for object substitution (paper, Alg. 1): add
// objects and initial atoms (e.g. affordance facts from the ROAR server),
// replace an object by another, and find what a plan needs of an object.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "roar/planner/ast.h"
#include "roar/planner/plan.h"

namespace roar::planner {

// Declares an object of `type`. NOT_FOUND for an unknown type;
// ALREADY_EXISTS if the name is taken with another type (same type: no-op).
absl::Status AddObject(const Domain& domain, Problem* problem, const std::string& name,
                       const std::string& type);

// Adds `(predicate args...)` to the initial state (no-op if present), before
// grounding. NOT_FOUND for an unknown predicate or object, INVALID_ARGUMENT
// for a wrong arity.
absl::Status AddInitialAtom(const Domain& domain, Problem* problem, const std::string& predicate,
                            const std::vector<std::string>& args);

// Makes every mention of object `from` in the problem (initial atoms,
// function values, goal) a mention of `to`. If `to` is not declared, `from`
// is renamed to `to` (keeping its type); otherwise `from` stays declared but
// unused. NOT_FOUND if `from` is unknown; a domain constant cannot be
// replaced (INVALID_ARGUMENT), since actions may name it.
absl::Status ReplaceObject(const Domain& domain, Problem* problem, const std::string& from,
                           const std::string& to);

// Replaces object `from` by `to` in every step's arguments; returns how
// many arguments changed.
int ReplaceObject(std::vector<PlanStep>* plan, const std::string& from, const std::string& to);

// The objects a plan's steps name, sorted, each once.
std::vector<std::string> ObjectsInPlan(const std::vector<PlanStep>& plan);

// A predicate of an action's precondition that mentions a parameter.
struct PredicateUse {
  std::string predicate;
  int position = 0;      // the parameter's 0-based argument position in the atom
  bool negated = false;  // the atom appears under an odd number of `not`
};

// For each parameter of `action` (by index), the precondition atoms that
// mention it; quantified parts are included, `=` is not. NOT_FOUND for an
// unknown action.
absl::StatusOr<std::vector<std::vector<PredicateUse>>> ParameterPredicates(
    const Domain& domain, const std::string& action);

// A ground precondition atom of a plan step that mentions an object.
struct ObjectRequirement {
  int step = 0;  // 0-based step index
  std::string action;
  std::string parameter;  // e.g. "?with"
  std::string predicate;  // e.g. "cutwith"
  std::vector<std::string> args;
  bool negated = false;
};

// Everything the steps of `plan` require of `object` in their preconditions
// (the affordance predicates of Alg. 1 are among them): for each step that
// takes the object as a parameter, each precondition atom mentioning that
// parameter, with the step's arguments filled in (quantified variables stay
// as `?x`). Unknown actions are skipped.
std::vector<ObjectRequirement> RequirementsOf(const Domain& domain,
                                              const std::vector<PlanStep>& plan,
                                              const std::string& object);

}  // namespace roar::planner
