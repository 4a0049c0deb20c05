// The h_add heuristic: the sum of the goal propositions' h_add costs, with
// the operators of the best-supporter relaxed plan as helpful actions.
#include "relaxation.h"

namespace roar::planner {
namespace {

std::unique_ptr<Heuristic> MakeAdd(const Task& task) {
  return MakeRelaxationHeuristic(task, RelaxationHeuristic::kAdd);
}

const HeuristicRegistrar kRegistered("add", "h_add of the delete relaxation (inadmissible)",
                                     &MakeAdd);

}  // namespace
}  // namespace roar::planner
