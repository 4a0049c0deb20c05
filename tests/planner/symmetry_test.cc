// Tests of the object symmetries (which objects are interchangeable, states
// that share a representative, plans mapped back to the real objects) and
// of the plan improvement of the anytime phase.
#include "symmetry.h"

#include <limits>
#include <set>

#include "pddl_generators.h"
#include "plan_improvement.h"
#include "roar/planner/planner.h"
#include "roar/planner/validator.h"
#include "search_common.h"
#include "test_util.h"

namespace roar::planner {
namespace {

Instance Generated(const std::string& domain_file, const std::string& problem) {
  Instance in;
  auto d = LoadDomain(DataFile(domain_file));
  EXPECT_TRUE(d.ok()) << d.status();
  if (!d.ok()) return in;
  in.domain = std::move(*d);
  auto p = ParseProblem(problem, "gen.pddl", in.domain);
  EXPECT_TRUE(p.ok()) << p.status();
  if (p.ok()) in.problem = std::move(*p);
  return in;
}

// The state whose true facts are `names` (as Task::FactName prints them).
std::vector<uint64_t> StateOf(const Task& task, const std::set<std::string>& names) {
  std::vector<uint64_t> s(std::max<size_t>((task.num_facts() + 63) / 64, 1), 0);
  size_t found = 0;
  for (int f = 0; f < task.num_facts(); ++f) {
    if (names.contains(task.FactName(f))) {
      s[f >> 6] |= uint64_t{1} << (f & 63);
      ++found;
    }
  }
  EXPECT_EQ(found, names.size()) << "a fact name is not a fact of the task";
  return s;
}

std::set<std::string> NamesOf(const Task& task, const std::vector<uint64_t>& s) {
  std::set<std::string> out;
  for (int f = 0; f < task.num_facts(); ++f) {
    if (Holds(s.data(), f)) out.insert(task.FactName(f));
  }
  return out;
}

// The operator called `name` (as Task::OperatorName prints it).
int Op(const Task& task, const std::string& name) {
  for (size_t o = 0; o < task.operators.size(); ++o) {
    if (task.OperatorName(static_cast<int>(o)) == name) return static_cast<int>(o);
  }
  ADD_FAILURE() << "no operator " << name;
  return 0;
}

TEST(Symmetry, TheBallsAndTheGrippersOfGripperAreInterchangeableTheRoomsAreNot) {
  Instance in = Generated("gripper-domain.pddl", testing::GripperProblem(5));
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  StateSymmetries s = StateSymmetries::Find(*task);
  // Five balls and two grippers; the robot starts in one room and every
  // ball must reach the other.
  EXPECT_EQ(s.symmetric_objects(), 7);
  EXPECT_EQ(s.num_generators(), 4 + 1);
}

TEST(Symmetry, AnObjectTheGoalSinglesOutIsNotInterchangeable) {
  Instance in = Generated("gripper-domain.pddl", testing::GripperProblem(5));
  // Only ball1 has to move: it is no longer like the other four.
  in.problem.goal.children.erase(in.problem.goal.children.begin() + 1,
                                 in.problem.goal.children.end());
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  ASSERT_EQ(task->goal_pos.size(), 1u);
  EXPECT_EQ(StateSymmetries::Find(*task).symmetric_objects(), 4 + 2);
}

TEST(Symmetry, StatesThatDifferBySwappedBallsShareTheirRepresentative) {
  Instance in = Generated("gripper-domain.pddl", testing::GripperProblem(4));
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  StateSymmetries s = StateSymmetries::Find(*task);
  ASSERT_FALSE(s.empty());
  auto with = [&](const std::string& ball_in_b, const std::string& carried, const std::string& g) {
    std::set<std::string> names = {"(at-robby rooma)", "(at " + ball_in_b + " roomb)",
                                   "(carry " + carried + " " + g + ")"};
    for (std::string b : {"ball1", "ball2", "ball3", "ball4"}) {
      if (b != ball_in_b && b != carried) names.insert("(at " + b + " rooma)");
    }
    names.insert(g == "left" ? "(free right)" : "(free left)");
    return StateOf(*task, names);
  };
  std::vector<uint64_t> a = with("ball1", "ball2", "left");
  std::vector<uint64_t> b = with("ball4", "ball3", "right");
  std::vector<uint64_t> c = with("ball2", "ball1", "left");
  std::vector<int> moved(task->num_facts());
  std::vector<uint64_t> ra = a, rb = b, rc = c;
  s.Canonicalize(ra.data(), &moved);
  s.Canonicalize(rb.data());
  s.Canonicalize(rc.data());
  EXPECT_EQ(ra, rb);
  EXPECT_EQ(ra, rc);
  // The representative is a permutation of the state: as many facts, one
  // ball in each room-B and carried role, and `moved` says where each went.
  std::set<std::string> names = NamesOf(*task, ra);
  EXPECT_EQ(names.size(), NamesOf(*task, a).size());
  int in_b = 0, carried = 0;
  for (const std::string& n : names) {
    in_b += n.find(" roomb)") != std::string::npos && n.starts_with("(at ball");
    carried += n.starts_with("(carry ");
  }
  EXPECT_EQ(in_b, 1);
  EXPECT_EQ(carried, 1);
  for (int f = 0; f < task->num_facts(); ++f) {
    EXPECT_EQ(Holds(a.data(), f), Holds(ra.data(), moved[f])) << task->FactName(f);
  }
  // A state that is not a permutation of `a` keeps a representative of its own.
  std::vector<uint64_t> other =
      StateOf(*task, {"(at-robby roomb)", "(at ball1 roomb)", "(carry ball2 left)", "(free right)",
                      "(at ball3 rooma)", "(at ball4 rooma)"});
  s.Canonicalize(other.data());
  EXPECT_NE(other, ra);
}

struct Case {
  std::string name;
  Instance instance;
};

std::vector<Case> SymmetricCases() {
  std::vector<Case> out;
  out.push_back({"gripper 6", Generated("gripper-domain.pddl", testing::GripperProblem(6))});
  out.push_back({"childsnack 4",
                 Generated("ipc/childsnack-domain.pddl", testing::ChildsnackProblem(4, 2, 3))});
  out.push_back(
      {"logistics", Generated("logistics-domain.pddl", testing::LogisticsProblem(2, 2, 1, 3, 5))});
  out.push_back(
      {"blocksworld 6", Generated("blocksworld-domain.pddl", testing::BlocksworldProblem(5, 4))});
  return out;
}

TEST(Symmetry, EverySearchReturnsValidPlansAndAstarTheSameOptimum) {
  for (Case& c : SymmetricCases()) {
    SCOPED_TRACE(c.name);
    const Instance& in = c.instance;
    for (const std::string search : {"astar", "gbfs-ff", "gbfs-eager", "lama"}) {
      SCOPED_TRACE(search);
      PlannerOptions o;
      o.search = search;
      // No anytime phase and no time limit: small tasks, the same result on
      // a loaded machine.
      o.anytime_seconds = 0;
      auto with = Solve(in.domain, in.problem, o);
      o.symmetry = false;
      auto without = Solve(in.domain, in.problem, o);
      ROAR_ASSERT_OK(with);
      ROAR_ASSERT_OK(without);
      ASSERT_EQ(with->status, SearchStatus::kSolved);
      ASSERT_EQ(without->status, SearchStatus::kSolved);
      ValidationResult v = ValidatePlan(in.domain, in.problem, with->plan);
      EXPECT_TRUE(v.valid) << v.message;
      EXPECT_EQ(v.cost, with->cost);
      EXPECT_EQ(without->search.symmetric_objects, 0);
      if (search == "astar") {
        EXPECT_EQ(with->cost, without->cost);
        if (with->search.symmetric_objects > 0) {
          EXPECT_LT(with->search.stored_states, without->search.stored_states);
        }
      }
    }
  }
}

// A tour over places that are all linked to each other: the places other
// than the start are interchangeable, and every fact `(link a b)` names two
// of them (the class is not sorted but swapped pair by pair). With costs,
// `expensive` makes one place unlike the others.
constexpr char kTourDomain[] = R"(
(define (domain tour)
  (:requirements :typing :action-costs)
  (:types place)
  (:predicates (at ?p - place) (visited ?p - place) (link ?a ?b - place))
  (:functions (total-cost) - number (length ?a ?b - place) - number)
  (:action go
    :parameters (?a ?b - place)
    :precondition (and (at ?a) (link ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (visited ?b) (increase (total-cost) (length ?a ?b)))))
)";

std::string TourProblem(int places, bool expensive) {
  std::string s = "(define (problem t) (:domain tour) (:objects";
  for (int i = 0; i < places; ++i) s += " p" + std::to_string(i);
  s += " - place) (:init (at p0) (visited p0)";
  for (int a = 0; a < places; ++a) {
    for (int b = 0; b < places; ++b) {
      if (a == b) continue;
      std::string pa = "p" + std::to_string(a), pb = "p" + std::to_string(b);
      int length = expensive && (a == 1 || b == 1) ? 5 : 1;
      s += " (link " + pa + " " + pb + ") (= (length " + pa + " " + pb + ") " +
           std::to_string(length) + ")";
    }
  }
  s += ") (:goal (and";
  for (int i = 0; i < places; ++i) s += " (visited p" + std::to_string(i) + ")";
  return s + ")) (:metric minimize (total-cost)))";
}

Instance Tour(int places, bool expensive) {
  Instance in;
  auto d = ParseDomain(kTourDomain, "tour.pddl");
  EXPECT_TRUE(d.ok()) << d.status();
  if (!d.ok()) return in;
  in.domain = std::move(*d);
  auto p = ParseProblem(TourProblem(places, expensive), "tour-p.pddl", in.domain);
  EXPECT_TRUE(p.ok()) << p.status();
  if (p.ok()) in.problem = std::move(*p);
  return in;
}

TEST(Symmetry, ClassesWhoseFactsNameTwoMembersAreSwappedPairByPair) {
  Instance in = Tour(6, /*expensive=*/false);
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  EXPECT_EQ(StateSymmetries::Find(*task).symmetric_objects(), 5);  // all but the start
  // A cost that singles p1 out splits it off.
  Instance costly = Tour(6, /*expensive=*/true);
  auto costly_task = Ground(costly.domain, costly.problem);
  ROAR_ASSERT_OK(costly_task);
  EXPECT_EQ(StateSymmetries::Find(*costly_task).symmetric_objects(), 4);
  for (bool expensive : {false, true}) {
    SCOPED_TRACE(expensive);
    Instance t = Tour(6, expensive);
    PlannerOptions o;
    o.search = "astar";
    auto with = Solve(t.domain, t.problem, o);
    o.symmetry = false;
    auto without = Solve(t.domain, t.problem, o);
    ROAR_ASSERT_OK(with);
    ROAR_ASSERT_OK(without);
    ASSERT_EQ(with->status, SearchStatus::kSolved);
    EXPECT_EQ(with->cost, expensive ? 5 + 4 : 5);  // p1 last: one expensive step
    EXPECT_EQ(with->cost, without->cost);
    EXPECT_LT(with->search.stored_states, without->search.stored_states);
    ValidationResult v = ValidatePlan(t.domain, t.problem, with->plan);
    EXPECT_TRUE(v.valid) << v.message;
    EXPECT_EQ(v.cost, with->cost);
  }
}

TEST(Symmetry, OnlyOneOfTheOperatorsWithSymmetricSuccessorsIsGenerated) {
  Instance in = Generated("gripper-domain.pddl", testing::GripperProblem(4));
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  StateSymmetries s = StateSymmetries::Find(*task);
  SuccessorGenerator successors(*task);
  std::vector<uint64_t> state = InitialState(*task, (task->num_facts() + 63) / 64);
  s.Canonicalize(state.data());
  s.Prepare(state.data());
  std::vector<int> applicable;
  successors.Applicable(state.data(), &applicable);
  std::set<std::string> kept;
  for (int op : applicable) {
    if (!s.IsRedundant(task->operators[op])) kept.insert(task->OperatorName(op));
  }
  // Four balls and two free grippers in room A: picking any ball with any
  // gripper leads to states that are all alike; moving (the domain lets the
  // robot move to the room it is in, too) is the other choice.
  EXPECT_EQ(applicable.size(), 4u * 2u + 2u);
  EXPECT_EQ(kept, (std::set<std::string>{"(pick ball1 rooma left)", "(move rooma roomb)",
                                         "(move rooma rooma)"}));
  // With one ball held, the other gripper and the three other balls are
  // still alike among themselves: one more pick, a drop, two moves.
  std::vector<uint64_t> next(state.size());
  ApplyOperator(*task, Op(*task, "(pick ball1 rooma left)"), state.data(), state.size(),
                next.data());
  s.Canonicalize(next.data());
  s.Prepare(next.data());
  successors.Applicable(next.data(), &applicable);
  int picks = 0, kept_ops = 0;
  for (int op : applicable) {
    if (s.IsRedundant(task->operators[op])) continue;
    ++kept_ops;
    picks += task->OperatorName(op).starts_with("(pick ");
  }
  EXPECT_EQ(picks, 1);
  EXPECT_EQ(kept_ops, 4);
}

TEST(Symmetry, LamaProvesTheOptimumOfSymmetricTasksInItsAnytimePhase) {
  for (Case& c : SymmetricCases()) {
    SCOPED_TRACE(c.name);
    const Instance& in = c.instance;
    PlannerOptions o;
    o.search = "astar";
    auto optimum = Solve(in.domain, in.problem, o);
    ROAR_ASSERT_OK(optimum);
    ASSERT_EQ(optimum->status, SearchStatus::kSolved);
    o.search = "lama";
    o.anytime_seconds = std::numeric_limits<double>::infinity();  // until proven optimal
    auto r = Solve(in.domain, in.problem, o);
    ROAR_ASSERT_OK(r);
    ASSERT_EQ(r->status, SearchStatus::kSolved);
    EXPECT_TRUE(r->search.proved_optimal);
    EXPECT_EQ(r->cost, optimum->cost);
    ValidationResult v = ValidatePlan(in.domain, in.problem, r->plan);
    EXPECT_TRUE(v.valid) << v.message;
    EXPECT_EQ(v.cost, r->cost);
  }
}

TEST(Symmetry, ChildsnackIsSolvedWithinABudgetTheFullStateSpaceExceeds) {
  // 16 children: greedy search serves a child who is not allergic with a
  // gluten-free sandwich and must then leave a dead-end region behind,
  // which is far smaller up to swapped sandwiches, trays and portions.
  Instance in = Generated("ipc/childsnack-domain.pddl", testing::ChildsnackProblem(16, 3, 2));
  PlannerOptions o;
  o.search = "lama";
  o.anytime_seconds = 0;
  o.limits.max_expansions = 100'000;
  auto with = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(with);
  ASSERT_EQ(with->status, SearchStatus::kSolved);
  EXPECT_TRUE(ValidatePlan(in.domain, in.problem, with->plan).valid);
  EXPECT_GT(with->search.symmetric_objects, 16);
  o.symmetry = false;
  auto without = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(without);
  EXPECT_EQ(without->status, SearchStatus::kExpansionLimit);
}

TEST(PlanImprovement, EliminationDropsWhatThePlanDoesNotNeed) {
  Instance in = Generated("gripper-domain.pddl", testing::GripperProblem(1));
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  SuccessorGenerator successors(*task);
  // A trip to room B and back before the real work.
  std::vector<int> plan = {Op(*task, "(move rooma roomb)"), Op(*task, "(move roomb rooma)"),
                           Op(*task, "(pick ball1 rooma left)"), Op(*task, "(move rooma roomb)"),
                           Op(*task, "(drop ball1 roomb left)")};
  TerminationCondition clock;
  PlanImprovementStatistics stats;
  int64_t cost = 0;
  std::vector<int> better = ImprovePlan(*task, successors, plan, TerminationCondition(), clock,
                                        {.give_up_at = 1e9, .max_states = 1000}, &cost, &stats);
  EXPECT_EQ(cost, 3);
  ASSERT_EQ(better.size(), 3u);
  EXPECT_EQ(task->OperatorName(better[0]), "(pick ball1 rooma left)");
  EXPECT_GE(stats.eliminations, 1);
  // The neighbourhood grew to every reachable state: 3 is the optimum.
  EXPECT_TRUE(stats.proved_optimal);
}

TEST(PlanImprovement, TheNeighbourhoodFindsACheaperPlanEliminationCannot) {
  Instance in = Generated("gripper-domain.pddl", testing::GripperProblem(2));
  auto task = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(task);
  SuccessorGenerator successors(*task);
  // One ball at a time: every action is needed, but carrying both at once
  // (pick, pick, move, drop, drop) takes 5 instead of 7.
  std::vector<int> plan = {Op(*task, "(pick ball1 rooma left)"), Op(*task, "(move rooma roomb)"),
                           Op(*task, "(drop ball1 roomb left)"), Op(*task, "(move roomb rooma)"),
                           Op(*task, "(pick ball2 rooma left)"), Op(*task, "(move rooma roomb)"),
                           Op(*task, "(drop ball2 roomb left)")};
  TerminationCondition clock;
  PlanImprovementStatistics stats;
  int64_t cost = 0;
  std::vector<int> better = ImprovePlan(*task, successors, plan, TerminationCondition(), clock,
                                        {.give_up_at = 1e9, .max_states = 100000}, &cost, &stats);
  EXPECT_EQ(cost, 5);
  EXPECT_EQ(stats.eliminations, 0);
  EXPECT_GE(stats.neighbourhoods, 1);
  std::vector<PlanStep> steps = PlanFromOperators(*task, better);
  ValidationResult v = ValidatePlan(in.domain, in.problem, steps);
  EXPECT_TRUE(v.valid) << v.message;
  EXPECT_EQ(v.cost, 5);
  // Out of time before it starts: the plan comes back as it was.
  PlanImprovementStatistics none;
  std::vector<int> same = ImprovePlan(*task, successors, plan, TerminationCondition(), clock,
                                      {.give_up_at = -1}, &cost, &none);
  EXPECT_EQ(same, plan);
  EXPECT_EQ(cost, 7);
}

TEST(PlanImprovement, TheNeighbourhoodsCountAgainstTheExpansionBudget) {
  // Without symmetry the neighbourhoods of a 12-ball gripper plan grow to
  // hundreds of thousands of states; a budget of 2,000 expansions past the
  // first plan stops them (it is checked every 256 states), and the plan
  // found so far is the answer.
  Instance in = Generated("gripper-domain.pddl", testing::GripperProblem(12));
  PlannerOptions o;
  o.search = "lama";
  o.symmetry = false;
  o.anytime_seconds = 0;
  auto first = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(first);
  ASSERT_EQ(first->status, SearchStatus::kSolved);
  o.anytime_seconds = std::numeric_limits<double>::infinity();
  auto unbounded = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(unbounded);
  o.limits.max_expansions = first->search.expanded + 2000;
  auto bounded = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(bounded);
  ASSERT_EQ(bounded->status, SearchStatus::kSolved);
  EXPECT_TRUE(ValidatePlan(in.domain, in.problem, bounded->plan).valid);
  EXPECT_GT(unbounded->search.improvement_states, 100'000);
  EXPECT_LE(bounded->search.expanded + bounded->search.improvement_states,
            o.limits.max_expansions + 20'000);
}

}  // namespace
}  // namespace roar::planner
