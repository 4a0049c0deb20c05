// The ground task the search works on (facts, operators, initial state,
// goal) and the grounder that builds it by relaxed reachability.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/planner/ast.h"
#include "roar/planner/limits.h"

namespace roar::planner {

// A conditional effect of a ground operator: if every `pre_pos` fact holds
// and no `pre_neg` fact holds in the state before, `fact` is added/deleted.
struct GroundConditionalEffect {
  std::vector<int> pre_pos;
  std::vector<int> pre_neg;
  int fact = 0;
  bool is_delete = false;
};

// A ground operator. Preconditions and effects mention fluent facts only
// (static atoms were decided during grounding).
struct GroundOperator {
  int action = -1;        // index into Domain::actions; -1 for artificial operators
  std::vector<int> args;  // objects bound to the action's parameters
  std::vector<int> pre_pos;
  std::vector<int> pre_neg;
  std::vector<int> add;  // unconditional; no fact is both added and deleted
  std::vector<int> del;
  std::vector<GroundConditionalEffect> conditional;
  int64_t cost = 1;
};

// Sizes and time of one grounding run.
struct GroundingStatistics {
  int64_t reachable_atoms = 0;   // fluent and static atoms found reachable
  int64_t static_atoms = 0;      // atoms of predicates no action changes
  int64_t operators = 0;         // ground operators kept
  int64_t pruned_operators = 0;  // instantiated, then dropped (e.g. undefined cost)
  double seconds = 0;
};

// A ground task with binary facts, STRIPS preconditions (positive and
// negative), conditional effects and integer action costs. It refers to the
// domain and problem it was ground from; keep them alive while using it.
struct Task {
  const Domain* domain = nullptr;
  const Problem* problem = nullptr;
  // Fact id -> atom; artificial facts (disjunctive goals) have predicate -2.
  std::vector<GroundAtom> facts;
  std::vector<GroundOperator> operators;
  std::vector<int> init;  // the facts true initially
  std::vector<int> goal_pos;
  std::vector<int> goal_neg;
  // True when every operator costs 1 (no metric, or all costs equal 1).
  bool unit_cost = true;
  GroundingStatistics stats;

  int num_facts() const { return static_cast<int>(facts.size()); }
  // `(on a b)` for a fact.
  std::string FactName(int fact) const;
  // `(stack a b)` for an operator, as written in IPC plan files.
  std::string OperatorName(int op) const;
  // Whether `op` only serves a disjunctive goal and is not part of plans.
  bool IsArtificial(int op) const { return operators[op].action < 0; }
  // Whether the task has artificial operators (a disjunctive goal).
  bool HasArtificialOperators() const {
    for (const GroundOperator& o : operators) {
      if (o.action < 0) return true;
    }
    return false;
  }
};

// Grounds `problem` (which must be of `domain`): relaxed reachability over
// the lifted actions (a Datalog-style fixpoint; unreachable actions are never
// instantiated), then static atoms and unreachable facts are compiled away.
// Disjunctive or quantified preconditions become several operators; a
// disjunctive goal gets artificial zero-cost operators. Returns
// DEADLINE_EXCEEDED when `stop` fires, RESOURCE_EXHAUSTED when a formula
// expands too far, INVALID_ARGUMENT for a problem the domain cannot ground.
absl::StatusOr<Task> Ground(const Domain& domain, const Problem& problem,
                            const TerminationCondition& stop = TerminationCondition());

}  // namespace roar::planner
