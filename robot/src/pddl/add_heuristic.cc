// The h_add heuristic: the sum of the goal propositions' h_add costs, with
// the operators of the best-supporter relaxed plan as helpful actions.
#include <memory>

#include "relaxation.h"

namespace roar::robot::pddl {
namespace {

class AddHeuristic final : public Heuristic {
 public:
  explicit AddHeuristic(const Task& task) : relaxed_(task, /*unit_cost=*/true) {}

  int64_t Evaluate(StateBits state, std::vector<int>* preferred) override {
    int64_t h = relaxed_.Explore(state, RelaxedTask::Combine::kSum);
    if (h == kDeadEnd) {
      if (preferred) preferred->clear();
      return h;
    }
    if (preferred) relaxed_.RelaxedPlan(preferred);
    return h;
  }
  bool admissible() const override { return false; }

 private:
  RelaxedTask relaxed_;
};

std::unique_ptr<Heuristic> MakeAdd(const Task& task) {
  return std::make_unique<AddHeuristic>(task);
}

const HeuristicRegistrar kAdd("add", "h_add of the delete relaxation (inadmissible)", &MakeAdd);

}  // namespace
}  // namespace roar::robot::pddl
