// What every search algorithm shares: applicable operators (a decision
// tree over preconditions), successor states, goal tests, plan extraction.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/planner/heuristic.h"
#include "roar/planner/search.h"
#include "state_registry.h"
#include "symmetry.h"

namespace roar::planner {

// Finds the operators applicable in a state by walking a decision tree whose
// inner nodes test one fact (true / false / don't care).
class SuccessorGenerator {
 public:
  explicit SuccessorGenerator(const Task& task);
  // Appends the applicable operators to `out` (cleared first).
  void Applicable(StateBits state, std::vector<int>* out) const;

 private:
  struct Node {
    int fact = -1;  // -1: no test, only operators and the don't-care child
    int child_true = -1, child_false = -1, child_any = -1;
    int ops_begin = 0, ops_end = 0;
  };
  std::vector<Node> nodes_;
  std::vector<int> ops_;
  mutable std::vector<int> stack_;
};

// Whether every fact of `pos` holds in `state` and none of `neg` does (a
// precondition, an effect condition, the goal).
inline bool ConditionsHold(StateBits state, const std::vector<int>& pos,
                           const std::vector<int>& neg) {
  for (int f : pos) {
    if (!Holds(state, f)) return false;
  }
  for (int f : neg) {
    if (Holds(state, f)) return false;
  }
  return true;
}

// Whether the operator's preconditions hold in `state`.
inline bool IsApplicable(const Task& task, int op, StateBits state) {
  const GroundOperator& o = task.operators[op];
  return ConditionsHold(state, o.pre_pos, o.pre_neg);
}

// The unpacked state after applying `op` in `state` (delete, then add;
// conditions are evaluated in `state`). `out` has as many words as `state`.
void ApplyOperator(const Task& task, int op, StateBits state, size_t num_words, uint64_t* out);

// Whether the goal holds.
bool IsGoal(const Task& task, StateBits state);

// The initial state as words.
std::vector<uint64_t> InitialState(const Task& task, size_t num_words);

// Rebuilds the operator sequence that leads to `goal` along parent links:
// for each step the cheapest operator that produces the child. Artificial
// operators are left out. Returns the plan and sets *cost. When the search
// stored representatives under `symmetries`, the steps between them are
// mapped back to the operators of the real states (INTERNAL if that fails,
// which would be a defect of the symmetries found).
absl::StatusOr<std::vector<int>> ExtractPlan(const Task& task, const StateRegistry& registry,
                                             const SuccessorGenerator& successors, uint32_t goal,
                                             int64_t* cost,
                                             const StateSymmetries* symmetries = nullptr);

// Finds the task's symmetries when `enabled` and records their size in `stats`.
StateSymmetries FindSymmetries(const Task& task, bool enabled, SearchStatistics* stats);

// Fills the registry figures of `stats`.
void RecordRegistry(const StateRegistry& registry, SearchStatistics* stats);

}  // namespace roar::planner
