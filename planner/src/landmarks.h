// Fact landmarks of the delete relaxation (the h^1 / Zhu-Givan landmarks:
// propositions every relaxed plan from the initial state achieves before a
// goal) and the landmark-count heuristic read off them.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "relaxation.h"

namespace roar::planner {

// The landmarks of a relaxed task, computed once from its initial state.
// Landmarks are propositions of the RelaxedTask ("fact" or "fact is false").
class Landmarks {
 public:
  // Computes them by label propagation to a fixpoint: LM(p) = {p} for
  // propositions of the initial state, and for others {p} plus the
  // intersection, over the operators that add p, of the union of their
  // preconditions' LM. When the propagation would exceed `work_budget`
  // element steps, only the goals are landmarks (a large task still gets
  // the goal count).
  explicit Landmarks(const RelaxedTask& relaxed, int64_t work_budget = 200'000'000);

  // Landmarks that are not goals and not true initially, each with the
  // goals (indices into RelaxedTask::goal()) it is a landmark of.
  struct Landmark {
    int prop;
    std::vector<int> goals;
    int64_t min_cost;  // the cheapest operator that adds it (real costs)
  };
  const std::vector<Landmark>& landmarks() const { return landmarks_; }
  // The cheapest real cost of an operator adding each goal proposition.
  const std::vector<int64_t>& goal_min_cost() const { return goal_min_cost_; }
  // Whether the propagation ran to its end (false: only goals).
  bool complete() const { return complete_; }

 private:
  std::vector<Landmark> landmarks_;
  std::vector<int64_t> goal_min_cost_;
  bool complete_ = true;
};

// The landmark-count heuristic: the goals false in a state, plus the
// landmarks false in it that some goal false in it needs (path-independent,
// so that states stay ⌈F/8⌉ bytes: no per-state record of accepted
// landmarks). With `unit_cost` each counts 1, otherwise the cost of its
// cheapest achiever. Preferred operators: the applicable operators that
// achieve a counted landmark or goal. Inadmissible; never reports dead ends.
std::unique_ptr<Heuristic> MakeLandmarkCount(const Task& task, bool unit_cost);

}  // namespace roar::planner
