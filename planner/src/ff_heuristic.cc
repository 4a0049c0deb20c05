// The FF heuristic: the cost of a relaxed plan read off h_add best
// supporters, with the plan's applicable operators as helpful actions.
#include "relaxation.h"

namespace roar::planner {
namespace {

std::unique_ptr<Heuristic> MakeFf(const Task& task) {
  return MakeRelaxationHeuristic(task, RelaxationHeuristic::kFf);
}

const HeuristicRegistrar kRegistered("ff",
                                     "FF relaxed-plan length with helpful actions (inadmissible)",
                                     &MakeFf);

}  // namespace
}  // namespace roar::planner
