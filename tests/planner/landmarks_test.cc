// Tests of the h^1 fact landmarks and the landmark-count heuristic.
#include "landmarks.h"

#include <algorithm>

#include "pddl_generators.h"
#include "roar/planner/planner.h"
#include "roar/planner/task.h"
#include "roar/planner/validator.h"
#include "search_common.h"
#include "test_util.h"

namespace roar::planner {
namespace {

int FactId(const Task& task, const std::string& name) {
  for (int f = 0; f < task.num_facts(); ++f) {
    if (task.FactName(f) == name) return f;
  }
  return -1;
}

TEST(PddlLandmarks, EveryRelaxedPlanGoesThroughThem) {
  // Gripper: every ball must be carried by one of two grippers, so no
  // `carry` fact is a landmark, but the robot must be in room B.
  Instance in = LoadInstance("gripper", "4");
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  RelaxedTask relaxed(*task, /*unit_cost=*/true);
  Landmarks lm(relaxed);
  EXPECT_TRUE(lm.complete());
  std::vector<std::string> names;
  for (const auto& l : lm.landmarks()) {
    ASSERT_LT(l.prop, task->num_facts());  // gripper has no negative conditions
    names.push_back(task->FactName(l.prop));
    EXPECT_EQ(l.goals.size(), relaxed.goal().size()) << names.back();
    EXPECT_EQ(l.min_cost, 1);
  }
  EXPECT_EQ(names, std::vector<std::string>{"(at-robby roomb)"});

  // Logistics: a package whose goal is in another city must be in an
  // airplane, which no single airplane fact is, but it must be at the
  // destination city's airport.
  Instance lg = LoadInstance("logistics", "2");
  auto t2 = Ground(lg.domain, lg.problem);
  ROAR_ASSERT_OK(t2);
  RelaxedTask r2(*t2, true);
  Landmarks lm2(r2);
  EXPECT_FALSE(lm2.landmarks().empty());
  for (const auto& l : lm2.landmarks()) EXPECT_FALSE(l.goals.empty());
}

TEST(PddlLandmarks, WithoutBudgetOnlyGoalsCount) {
  Instance in = LoadInstance("gripper", "4");
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  RelaxedTask relaxed(*task, true);
  Landmarks lm(relaxed, /*work_budget=*/0);
  EXPECT_FALSE(lm.complete());
  EXPECT_TRUE(lm.landmarks().empty());
}

TEST(PddlLandmarkCount, CountsFalseGoalsAndTheLandmarksTheyStillNeed) {
  Instance in = LoadInstance("gripper", "4");
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  auto h = MakeLandmarkCount(*task, /*unit_cost=*/true);
  EXPECT_FALSE(h->admissible());
  size_t words = (task->num_facts() + 63) / 64;
  std::vector<uint64_t> s = InitialState(*task, words);
  std::vector<int> preferred;
  // Four balls to deliver and the robot to move to room B.
  EXPECT_EQ(h->Evaluate(s.data(), &preferred), 5);
  // The move to room B is the only applicable operator that adds one.
  ASSERT_EQ(preferred.size(), 1u);
  EXPECT_EQ(task->OperatorName(preferred[0]), "(move rooma roomb)");
  int robby_b = FactId(*task, "(at-robby roomb)");
  int robby_a = FactId(*task, "(at-robby rooma)");
  ASSERT_GE(robby_b, 0);
  ASSERT_GE(robby_a, 0);
  s[robby_a >> 6] &= ~(uint64_t{1} << (robby_a & 63));
  s[robby_b >> 6] |= uint64_t{1} << (robby_b & 63);
  EXPECT_EQ(h->Evaluate(s.data(), nullptr), 4);
  // With every ball delivered nothing is needed, the robot's room included.
  for (int b = 1; b <= 4; ++b) {
    int at_a = FactId(*task, "(at ball" + std::to_string(b) + " rooma)");
    int at_b = FactId(*task, "(at ball" + std::to_string(b) + " roomb)");
    s[at_a >> 6] &= ~(uint64_t{1} << (at_a & 63));
    s[at_b >> 6] |= uint64_t{1} << (at_b & 63);
  }
  s[robby_b >> 6] &= ~(uint64_t{1} << (robby_b & 63));
  s[robby_a >> 6] |= uint64_t{1} << (robby_a & 63);
  EXPECT_EQ(h->Evaluate(s.data(), nullptr), 0);
}

TEST(PddlLandmarkCount, GuidesGreedySearchToValidPlans) {
  for (uint32_t seed : {1u, 2u}) {
    auto d = LoadDomain(DataFile("blocksworld-domain.pddl"));
    ROAR_ASSERT_OK(d);
    auto p = ParseProblem(testing::BlocksworldProblem(8, seed), "b.pddl", *d);
    ROAR_ASSERT_OK(p);
    PlannerOptions o;
    o.search = "gbfs-ff";
    o.heuristic = "lmcount";
    o.limits.time_seconds = 30;
    auto r = Solve(*d, *p, o);
    ROAR_ASSERT_OK(r);
    ASSERT_EQ(r->status, SearchStatus::kSolved);
    EXPECT_TRUE(ValidatePlan(*d, *p, r->plan).valid);
  }
}

}  // namespace
}  // namespace roar::planner
