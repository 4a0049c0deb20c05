// Tests of grounding: relaxed reachability, static pruning, conditional
// effects, disjunctive and unreachable goals, atoms added before grounding.
#include <set>

#include "roar/planner/problem_edit.h"
#include "roar/planner/task.h"
#include "test_util.h"

namespace roar::planner {
namespace {

std::set<std::string> OperatorNames(const Task& t) {
  std::set<std::string> out;
  for (size_t o = 0; o < t.operators.size(); ++o) out.insert(t.OperatorName(static_cast<int>(o)));
  return out;
}

TEST(PddlGrounding, GripperHasOnlyFluentFactsAndEveryReachableOperator) {
  Instance in = LoadInstance("gripper", "4");
  auto t = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(t);
  // at-robby 2 + at 4x2 + free 2 + carry 4x2; room/ball/gripper are static.
  EXPECT_EQ(t->num_facts(), 20);
  // move 2x2, pick and drop 4 balls x 2 rooms x 2 grippers each.
  EXPECT_EQ(t->operators.size(), 36u);
  EXPECT_EQ(t->stats.static_atoms, 8);
  for (const GroundOperator& o : t->operators) {
    for (int f : o.pre_pos) EXPECT_NE(in.domain.predicates[t->facts[f].predicate].name, "ball");
  }
  EXPECT_TRUE(t->unit_cost);
}

TEST(PddlGrounding, UnreachableActionsAreNeverInstantiated) {
  Instance in = LoadInstance("logistics", "2");
  auto t = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(t);
  auto names = OperatorNames(*t);
  EXPECT_TRUE(names.count("(drive-truck t1 l1 a1 c1)"));
  // Trucks stay in their city: t1 never reaches city 2, so nothing there is loaded into it.
  EXPECT_FALSE(names.count("(drive-truck t1 l1 l2 c1)"));
  EXPECT_FALSE(names.count("(load-truck p2 t1 a2)"));
  // Typing: a truck is never loaded as a package, a plane never drives.
  for (const std::string& n : names) {
    EXPECT_EQ(n.find("(load-truck t"), std::string::npos) << n;
    EXPECT_EQ(n.find("(drive-truck plane"), std::string::npos) << n;
  }
  // Facts: at for every reachable (object, place), in for every (package, vehicle).
  for (int f = 0; f < t->num_facts(); ++f) EXPECT_NE(t->FactName(f), "(at t1 l2)");
}

TEST(PddlGrounding, ConditionalEffectsBecomeGroundConditionalEffects) {
  Instance in = LoadInstance("briefcase", "swap");
  auto t = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(t);
  int moves = 0;
  for (size_t o = 0; o < t->operators.size(); ++o) {
    const GroundOperator& op = t->operators[o];
    if (in.domain.actions[op.action].name != "move") continue;
    ++moves;
    // (not (= ?m ?l)) removed the moves to the same place.
    EXPECT_NE(op.args[0], op.args[1]);
    // Two portables, each with an add and a delete under (in ?x).
    EXPECT_EQ(op.conditional.size(), 4u) << t->OperatorName(static_cast<int>(o));
    for (const auto& e : op.conditional) EXPECT_EQ(e.pre_pos.size(), 1u);
  }
  EXPECT_EQ(moves, 2);
}

TEST(PddlGrounding, NegativePreconditionsOnFluentsAreKept) {
  Instance in = LoadInstance("sokoban", "3x3");
  auto t = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(t);
  bool found = false;
  for (size_t o = 0; o < t->operators.size(); ++o) {
    if (t->OperatorName(static_cast<int>(o)) != "(move c12 c22 down)") continue;
    found = true;
    const GroundOperator& op = t->operators[o];
    ASSERT_EQ(op.pre_neg.size(), 1u);
    EXPECT_EQ(t->FactName(op.pre_neg[0]), "(box c22)");
  }
  EXPECT_TRUE(found);
  // (not (wall ?to)) is static: no move into the wall cell exists.
  EXPECT_FALSE(OperatorNames(*t).count("(move c13 c23 down)"));
  EXPECT_EQ(t->goal_neg.size(), 2u);
}

constexpr const char* kSwitchDomain =
    "(define (domain switches)\n"
    "  (:requirements :strips :disjunctive-preconditions)\n"
    "  (:predicates (on ?x) (off ?x) (works ?x))\n"
    "  (:action flip :parameters (?x) :precondition (and (off ?x) (works ?x))\n"
    "    :effect (and (on ?x) (not (off ?x)))))\n";

TEST(PddlGrounding, DisjunctiveGoalsGetArtificialOperators) {
  auto d = ParseDomain(kSwitchDomain, "switches.pddl");
  ROAR_ASSERT_OK(d);
  auto p = ParseProblem(
      "(define (problem p) (:domain switches) (:objects a b)\n"
      "  (:init (off a) (off b) (works b)) (:goal (or (on a) (on b))))",
      "p.pddl", *d);
  ROAR_ASSERT_OK(p);
  auto t = Ground(*d, *p);
  ROAR_ASSERT_OK(t);
  // (on a) is unreachable (a does not work), so only one option remains and
  // the goal is that option directly.
  ASSERT_EQ(t->goal_pos.size(), 1u);
  EXPECT_EQ(t->FactName(t->goal_pos[0]), "(on b)");
  ROAR_ASSERT_OK(AddInitialAtom(*d, &*p, "works", {"a"}));
  auto t2 = Ground(*d, *p);
  ROAR_ASSERT_OK(t2);
  ASSERT_EQ(t2->goal_pos.size(), 1u);
  EXPECT_EQ(t2->FactName(t2->goal_pos[0]), "(goal-reached)");
  int artificial = 0;
  for (size_t o = 0; o < t2->operators.size(); ++o)
    artificial += t2->IsArtificial(static_cast<int>(o));
  EXPECT_EQ(artificial, 2);
}

TEST(PddlGrounding, AtomsAddedBeforeGroundingEnableOperators) {
  auto d = ParseDomain(kSwitchDomain, "switches.pddl");
  ROAR_ASSERT_OK(d);
  auto p = ParseProblem(
      "(define (problem p) (:domain switches) (:objects a) (:init (off a)) (:goal (on a)))",
      "p.pddl", *d);
  ROAR_ASSERT_OK(p);
  auto t = Ground(*d, *p);
  ROAR_ASSERT_OK(t);
  EXPECT_TRUE(OperatorNames(*t).empty());
  // The goal is unreachable: an artificial goal fact nothing adds.
  EXPECT_EQ(t->FactName(t->goal_pos[0]), "(goal-reached)");
  ROAR_ASSERT_OK(AddInitialAtom(*d, &*p, "works", {"a"}));
  auto t2 = Ground(*d, *p);
  ROAR_ASSERT_OK(t2);
  EXPECT_EQ(OperatorNames(*t2), (std::set<std::string>{"(flip a)"}));
}

TEST(PddlGrounding, StaticGoalsAreDecidedAndCostsComeFromFunctions) {
  Instance in = LoadInstance("roads", "diamond");
  auto t = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(t);
  EXPECT_FALSE(t->unit_cost);
  for (size_t o = 0; o < t->operators.size(); ++o) {
    std::string n = t->OperatorName(static_cast<int>(o));
    int64_t expected = n == "(drive a b)" ? 1 : n == "(drive b d)" ? 5 : 2;
    EXPECT_EQ(t->operators[o].cost, expected) << n;
  }
}

TEST(PddlGrounding, QuantifiedAndDisjunctivePreconditionsAreCompiled) {
  Instance in = LoadInstance("lights", "report");
  auto t = Ground(in.domain, in.problem);
  ROAR_ASSERT_OK(t);
  auto names = OperatorNames(*t);
  // `or` over the door direction: both ways through each door.
  EXPECT_TRUE(names.count("(go r1 hall)"));
  EXPECT_TRUE(names.count("(go hall r1)"));
  EXPECT_FALSE(names.count("(go hall r2)"));
  EXPECT_TRUE(names.count("(switch-power)"));
  // go-home excludes the constant hall itself.
  EXPECT_FALSE(names.count("(go-home hall)"));
  // report r2 needs every device of r2 on: the forall became preconditions.
  for (size_t o = 0; o < t->operators.size(); ++o) {
    if (t->OperatorName(static_cast<int>(o)) != "(report r2)") continue;
    std::set<std::string> pre;
    for (int f : t->operators[o].pre_pos) pre.insert(t->FactName(f));
    EXPECT_TRUE(pre.count("(on l1)"));
    EXPECT_TRUE(pre.count("(on f1)"));
    EXPECT_FALSE(pre.count("(on l2)"));
  }
}

TEST(PddlGrounding, AStopRequestAbortsGrounding) {
  Instance in = LoadInstance("gripper", "4");
  std::stop_source stop;
  stop.request_stop();
  auto t = Ground(in.domain, in.problem, TerminationCondition({}, stop.get_token()));
  EXPECT_EQ(t.status().code(), absl::StatusCode::kDeadlineExceeded);
}

}  // namespace
}  // namespace roar::planner
