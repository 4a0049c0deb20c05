// Reading PDDL domain and problem files into the lifted model (ast.h).
//
// Supported: STRIPS with :typing (hierarchies, `either`), :negative-preconditions
// (also in goals), :equality (also undeclared), constants, :disjunctive-,
// :existential-, :universal-preconditions (`or`, `imply`, `exists`, `forall`),
// :conditional-effects (`forall`/`when` in effects) and :action-costs
// (`(increase (total-cost) N)` or a static function term). Names are case
// insensitive and stored lower case. Errors are INVALID_ARGUMENT (UNIMPLEMENTED
// for constructs outside the subset, NOT_FOUND for a missing file) and read
// "FILE:LINE:COLUMN: expected ..., found ...".
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "roar/planner/ast.h"

namespace roar::planner {

// Parses a domain from text; `file` names it in error messages.
absl::StatusOr<Domain> ParseDomain(std::string_view text, const std::string& file);

// Parses a problem of `domain` from text; objects, predicates and functions
// are resolved against it.
absl::StatusOr<Problem> ParseProblem(std::string_view text, const std::string& file,
                                     const Domain& domain);

// Reads and parses a domain file.
absl::StatusOr<Domain> LoadDomain(const std::string& path);

// Reads and parses a problem file of `domain`.
absl::StatusOr<Problem> LoadProblem(const std::string& path, const Domain& domain);

}  // namespace roar::planner
