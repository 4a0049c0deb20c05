// The blind heuristic: 0 in goal states, the cheapest operator cost
// elsewhere; a baseline that shows what a heuristic buys.
#include <algorithm>
#include <memory>

#include "search_common.h"

namespace roar::planner {
namespace {

class BlindHeuristic final : public Heuristic {
 public:
  explicit BlindHeuristic(const Task& task) : task_(task) {
    for (const GroundOperator& o : task.operators) min_cost_ = std::min(min_cost_, o.cost);
    if (task.operators.empty()) min_cost_ = 0;
  }
  int64_t Evaluate(StateBits state, std::vector<int>* preferred) override {
    if (preferred) preferred->clear();
    return IsGoal(task_, state) ? 0 : min_cost_;
  }
  bool admissible() const override { return true; }

 private:
  const Task& task_;
  int64_t min_cost_ = INT64_MAX;
};

std::unique_ptr<Heuristic> MakeBlind(const Task& task) {
  return std::make_unique<BlindHeuristic>(task);
}

const HeuristicRegistrar kBlind("blind", "0 at goals, else the cheapest operator cost (admissible)",
                                &MakeBlind);

}  // namespace
}  // namespace roar::planner
