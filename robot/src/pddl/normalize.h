// Normal forms of conditions for grounding: disjunctive normal form with
// universal quantifiers expanded over the problem's objects.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "roar/robot/pddl/ast.h"

namespace roar::robot::pddl {

// A literal: an atom (possibly `=`) or its negation.
struct Literal {
  bool negated = false;
  Atom atom;
};

// A conjunction of literals under existential variables of the scope.
struct Conjunction {
  std::vector<int> variables;
  std::vector<Literal> literals;
};

// The objects of `problem` that fit each type of `domain`: result[t] lists
// the objects whose type is t or a subtype.
std::vector<std::vector<int>> ObjectsByType(const Domain& domain, const Problem& problem);

// The objects fitting a type union, ascending.
std::vector<int> ObjectsOf(const std::vector<std::vector<int>>& by_type, const TypeSet& set);

// `c` as a disjunction of conjunctions. `forall` (and `exists` under
// negation) is expanded over the objects of its variables' types; `exists`
// becomes variables of the conjunction, or is expanded as well when
// `expand_exists`. RESOURCE_EXHAUSTED past `max_terms` conjunctions.
absl::StatusOr<std::vector<Conjunction>> ToDnf(const Condition& c,
                                               const std::vector<Variable>& scope,
                                               const std::vector<std::vector<int>>& by_type,
                                               bool expand_exists, size_t max_terms = 200000);

}  // namespace roar::robot::pddl
