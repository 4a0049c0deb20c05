// The LM-cut heuristic with a choice of how h_max is brought up to date
// after each cut, so that tests can compare the two.
#pragma once

#include <memory>

#include "roar/planner/heuristic.h"

namespace roar::planner {

// How LM-cut recomputes h_max and the supporters after discounting a cut.
enum class LmCutUpdate {
  kIncremental,  // only the values the discount lowers (what "lmcut" uses)
  kFresh,        // a full exploration under the discounted costs
};

// LM-cut for `task` (which outlives it); both updates give the same values.
std::unique_ptr<Heuristic> MakeLmCut(const Task& task, LmCutUpdate update);

}  // namespace roar::planner
