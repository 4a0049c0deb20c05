// Tests of the LM-cut heuristic: its incremental h_max update after each cut
// gives the values of a fresh exploration per cut.
#include "lmcut_heuristic.h"

#include <random>

#include "pddl_generators.h"
#include "roar/planner/task.h"
#include "search_common.h"
#include "test_util.h"

namespace roar::planner {
namespace {

using testing::BlocksworldProblem;
using testing::ChildsnackProblem;
using testing::GripperProblem;
using testing::LogisticsProblem;

// LM-cut with both updates on the states of random walks from the initial
// state (restarted there at dead ends); returns how many states had h > 0.
int CompareOnRandomWalks(const Task& task, uint32_t seed, int walks, int steps) {
  auto incremental = MakeLmCut(task, LmCutUpdate::kIncremental);
  auto fresh = MakeLmCut(task, LmCutUpdate::kFresh);
  SuccessorGenerator successors(task);
  const size_t words = std::max<size_t>((task.num_facts() + 63) / 64, 1);
  std::mt19937 rng(seed);
  std::vector<int> applicable;
  int informative = 0;
  for (int w = 0; w < walks; ++w) {
    std::vector<uint64_t> state = InitialState(task, words), next(words);
    for (int s = 0; s < steps; ++s) {
      const int64_t expected = fresh->Evaluate(state.data(), nullptr);
      const int64_t h = incremental->Evaluate(state.data(), nullptr);
      EXPECT_EQ(h, expected) << "walk " << w << ", step " << s;
      if (h != expected) return informative;
      if (expected == Heuristic::kDeadEnd) break;
      if (expected > 0) ++informative;
      successors.Applicable(state.data(), &applicable);
      if (applicable.empty()) break;
      const int op = applicable[rng() % applicable.size()];
      ApplyOperator(task, op, state.data(), words, next.data());
      state.swap(next);
    }
  }
  return informative;
}

TEST(PddlLmCut, IncrementalUpdateGivesTheValuesOfAFreshExploration) {
  struct Case {
    std::string family, name;
  };
  const std::vector<Case> files = {
      {"ipc/visitall", "p02"}, {"ipc/elevators", "p01"}, {"ipc/sokoban", "p01"},
      {"gripper", "4"},        {"logistics", "2"},       {"blocksworld", "4"},
      {"briefcase", "swap"},   {"lights", "report"},
  };
  for (const Case& c : files) {
    SCOPED_TRACE(c.family + "-" + c.name);
    Instance in = LoadInstance(c.family, c.name);
    auto task = Ground(in.domain, in.problem);
    ROAR_ASSERT_OK(task);
    EXPECT_GT(CompareOnRandomWalks(*task, 7, 10, 40), 0);
  }
  // Generated tasks: larger, and childsnack with many ties.
  struct Generated {
    std::string name, domain_file, problem;
  };
  const std::vector<Generated> generated = {
      {"gripper-12", "gripper-domain.pddl", GripperProblem(12)},
      {"blocks-10", "blocksworld-domain.pddl", BlocksworldProblem(10, 3)},
      {"logistics", "logistics-domain.pddl", LogisticsProblem(3, 3, 2, 6, 5)},
      {"childsnack", "ipc/childsnack-domain.pddl", ChildsnackProblem(6, 2, 9)},
  };
  for (const Generated& g : generated) {
    SCOPED_TRACE(g.name);
    auto domain = LoadDomain(DataFile(g.domain_file));
    ROAR_ASSERT_OK(domain);
    auto problem = ParseProblem(g.problem, g.name + ".pddl", *domain);
    ROAR_ASSERT_OK(problem);
    auto task = Ground(*domain, *problem);
    ROAR_ASSERT_OK(task);
    EXPECT_GT(CompareOnRandomWalks(*task, 11, 5, 60), 0);
  }
}

}  // namespace
}  // namespace roar::planner
