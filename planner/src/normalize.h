// Normal forms of conditions for grounding: disjunctive normal form with
// universal quantifiers expanded over the problem's objects.
#pragma once

#include <functional>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/planner/ast.h"

namespace roar::planner {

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

// Decides an atom that is known before search (ground `=`, static atoms),
// or returns nullopt.
using AtomOracle = std::function<std::optional<bool>(const Atom&)>;

// `c` as a disjunction of conjunctions. `forall` (and `exists` under
// negation) is expanded over the objects of its variables' types; `exists`
// becomes variables of the conjunction, or is expanded as well when
// `expand_exists`. Atoms the oracle decides become true or false, and
// conjunctions that contain another are dropped, which keeps expansions of
// `imply` over static predicates small. RESOURCE_EXHAUSTED past `max_terms`
// conjunctions.
absl::StatusOr<std::vector<Conjunction>> ToDnf(const Condition& c,
                                               const std::vector<Variable>& scope,
                                               const std::vector<std::vector<int>>& by_type,
                                               bool expand_exists, const AtomOracle& oracle = {},
                                               size_t max_terms = 200000);

}  // namespace roar::planner
