// The h_max heuristic: the costliest goal proposition under max-propagation
// of the delete relaxation (admissible and consistent).
#include <memory>

#include "relaxation.h"

namespace roar::robot::pddl {
namespace {

class HmaxHeuristic final : public Heuristic {
 public:
  explicit HmaxHeuristic(const Task& task) : relaxed_(task, /*unit_cost=*/false) {}

  int64_t Evaluate(StateBits state, std::vector<int>* preferred) override {
    if (preferred) preferred->clear();
    return relaxed_.Explore(state, RelaxedTask::Combine::kMax);
  }
  bool admissible() const override { return true; }

 private:
  RelaxedTask relaxed_;
};

std::unique_ptr<Heuristic> MakeHmax(const Task& task) {
  return std::make_unique<HmaxHeuristic>(task);
}

const HeuristicRegistrar kHmax("hmax", "h_max of the delete relaxation (admissible)", &MakeHmax);

}  // namespace
}  // namespace roar::robot::pddl
