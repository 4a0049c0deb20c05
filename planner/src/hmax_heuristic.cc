// The h_max heuristic: the costliest goal proposition under max-propagation
// of the delete relaxation (admissible and consistent).
#include "relaxation.h"

namespace roar::planner {
namespace {

std::unique_ptr<Heuristic> MakeHmax(const Task& task) {
  return MakeRelaxationHeuristic(task, RelaxationHeuristic::kMax);
}

const HeuristicRegistrar kRegistered("hmax", "h_max of the delete relaxation (admissible)",
                                     &MakeHmax);

}  // namespace
}  // namespace roar::planner
