// The FF heuristic: the cost of a relaxed plan read off h_add best
// supporters, with the plan's applicable operators as helpful actions.
#include <memory>

#include "relaxation.h"

namespace roar::robot::pddl {
namespace {

class FfHeuristic final : public Heuristic {
 public:
  // Greedy search only needs guidance, so relaxed plans count actions
  // (unit cost), which is cheaper to compute and usually guides better.
  explicit FfHeuristic(const Task& task) : relaxed_(task, /*unit_cost=*/true) {}

  int64_t Evaluate(StateBits state, std::vector<int>* preferred) override {
    if (relaxed_.Explore(state, RelaxedTask::Combine::kSum) == kDeadEnd) {
      if (preferred) preferred->clear();
      return kDeadEnd;
    }
    return relaxed_.RelaxedPlan(preferred);
  }
  bool admissible() const override { return false; }

 private:
  RelaxedTask relaxed_;
};

std::unique_ptr<Heuristic> MakeFf(const Task& task) { return std::make_unique<FfHeuristic>(task); }

const HeuristicRegistrar kFf("ff", "FF relaxed-plan length with helpful actions (inadmissible)",
                             &MakeFf);

}  // namespace
}  // namespace roar::robot::pddl
