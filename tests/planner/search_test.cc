// Tests of the search algorithms: valid plans everywhere, optimal lengths
// with A*, a heuristic that beats blind search on generated instances,
// "no plan" for unsolvable tasks, and every limit.
#include "roar/planner/search.h"

#include <limits>

#include "pddl_generators.h"
#include "roar/planner/planner.h"
#include "roar/planner/validator.h"
#include "test_util.h"

namespace roar::planner {
namespace {

struct Known {
  std::string family, name;
  size_t optimal_length;  // 0: not unique (zero-cost actions), not checked
  int64_t optimal_cost;
};

const std::vector<Known>& KnownInstances() {
  static const std::vector<Known> known = {
      {"blocksworld", "sussman", 6, 6},
      {"blocksworld", "4", 8, 8},
      {"gripper", "4", 11, 11},
      {"logistics", "2", 11, 11},
      {"sokoban", "3x3", 4, 4},
      {"briefcase", "swap", 5, 5},
      {"roads", "diamond", 2, 4},
      {"lights", "report", 7, 7},
      // IPC-style, with action costs: optimal plans differ in length.
      {"ipc/sokoban", "p01", 0, 5},
      {"ipc/elevators", "p01", 0, 21},
  };
  return known;
}

PlannerResult SolveOrDie(const Instance& in, const std::string& search,
                         const std::string& heuristic = "") {
  PlannerOptions o;
  o.search = search;
  o.heuristic = heuristic;
  o.limits.time_seconds = 30;
  auto r = Solve(in.domain, in.problem, o);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *r : PlannerResult{};
}

TEST(PddlSearch, GreedyPlansPassTheValidator) {
  for (const Known& k : KnownInstances()) {
    SCOPED_TRACE(k.family + "-" + k.name);
    Instance in = LoadInstance(k.family, k.name);
    for (const auto& [search, h] : std::vector<std::pair<std::string, std::string>>{
             {"gbfs-ff", ""}, {"gbfs-ff", "add"}, {"gbfs-eager", ""}, {"gbfs-eager", "add"}}) {
      SCOPED_TRACE(search + " " + h);
      PlannerResult r = SolveOrDie(in, search, h);
      ASSERT_EQ(r.status, SearchStatus::kSolved);
      ValidationResult v = ValidatePlan(in.domain, in.problem, r.plan);
      EXPECT_TRUE(v.valid) << v.message;
      EXPECT_EQ(v.cost, r.cost);
      EXPECT_GE(r.cost, k.optimal_cost);
    }
  }
}

TEST(PddlSearch, AstarFindsTheKnownOptimum) {
  for (const Known& k : KnownInstances()) {
    SCOPED_TRACE(k.family + "-" + k.name);
    Instance in = LoadInstance(k.family, k.name);
    for (const std::string h : {"", "lmcut", "hmax", "blind"}) {
      SCOPED_TRACE("heuristic " + h);
      PlannerResult r = SolveOrDie(in, "astar", h);
      ASSERT_EQ(r.status, SearchStatus::kSolved);
      if (k.optimal_length > 0) {
        EXPECT_EQ(r.plan.size(), k.optimal_length);
      }
      EXPECT_EQ(r.cost, k.optimal_cost);
      ValidationResult v = ValidatePlan(in.domain, in.problem, r.plan);
      EXPECT_TRUE(v.valid) << v.message;
      EXPECT_EQ(v.cost, k.optimal_cost);
    }
  }
}

// Parses generated blocksworld instances against the data domain.
Instance Blocks(int n, uint32_t seed) {
  Instance in;
  auto d = LoadDomain(DataFile("blocksworld-domain.pddl"));
  EXPECT_TRUE(d.ok()) << d.status();
  in.domain = std::move(*d);
  auto p = ParseProblem(testing::BlocksworldProblem(n, seed), "gen.pddl", in.domain);
  EXPECT_TRUE(p.ok()) << p.status();
  in.problem = std::move(*p);
  return in;
}

TEST(PddlSearch, LmCutGuidesAstarThroughVisitAllAlmostStraight) {
  // LM-cut's value at the start is the optimum (47). When the incremental
  // h_max update after each cut kept supporters a fresh exploration would
  // have changed, or ties went to the precondition listed first, it fell far
  // below it on the states after, and A* needed 100,000s of expansions.
  Instance in = LoadInstance("ipc/visitall", "p02");
  PlannerOptions o;
  o.search = "astar";
  o.limits.max_expansions = 1000;
  auto r = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(r);
  ASSERT_EQ(r->status, SearchStatus::kSolved);
  EXPECT_EQ(r->cost, 47);
  EXPECT_EQ(r->search.initial_h, 47);
  EXPECT_LE(r->search.expanded, 200);
}

TEST(PddlSearch, LamaPlansPassTheValidatorAndItsAnytimePhaseReachesTheOptimum) {
  for (const Known& k : KnownInstances()) {
    SCOPED_TRACE(k.family + "-" + k.name);
    Instance in = LoadInstance(k.family, k.name);
    PlannerOptions o;
    o.search = "lama";
    o.anytime_seconds = std::numeric_limits<double>::infinity();  // until proven optimal
    o.limits.time_seconds = 60;
    auto r = Solve(in.domain, in.problem, o);
    ROAR_ASSERT_OK(r);
    ASSERT_EQ(r->status, SearchStatus::kSolved);
    ValidationResult v = ValidatePlan(in.domain, in.problem, r->plan);
    EXPECT_TRUE(v.valid) << v.message;
    EXPECT_EQ(v.cost, r->cost);
    EXPECT_EQ(r->cost, k.optimal_cost);
    EXPECT_TRUE(r->search.proved_optimal);
    EXPECT_GE(r->search.first_cost, r->cost);
    EXPECT_EQ(r->search.first_cost > r->cost, r->search.improvements > 0);
  }
}

TEST(PddlSearch, LamaWithoutAnytimeBudgetReturnsItsFirstPlan) {
  Instance in = Blocks(12, 2);
  PlannerOptions o;
  o.search = "lama";
  o.anytime_seconds = 0;
  auto r = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(r);
  ASSERT_EQ(r->status, SearchStatus::kSolved);
  EXPECT_EQ(r->search.improvements, 0);
  EXPECT_EQ(r->search.first_cost, r->cost);
  EXPECT_TRUE(ValidatePlan(in.domain, in.problem, r->plan).valid);
  // lama brings its own heuristics.
  o.heuristic = "ff";
  EXPECT_EQ(Solve(in.domain, in.problem, o).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(PddlSearch, LamaPlansGeneratedChildsnackTasksWithPackedStates) {
  auto d = LoadDomain(DataFile("ipc/childsnack-domain.pddl"));
  ROAR_ASSERT_OK(d);
  for (int children : {6, 10}) {
    SCOPED_TRACE(children);
    auto p = ParseProblem(testing::ChildsnackProblem(children, 3, 1), "c.pddl", *d);
    ROAR_ASSERT_OK(p);
    PlannerOptions o;
    o.search = "lama";
    o.anytime_seconds = 0;
    o.limits.max_expansions = 20000;
    auto r = Solve(*d, *p, o);
    ROAR_ASSERT_OK(r);
    ASSERT_EQ(r->status, SearchStatus::kSolved);
    EXPECT_TRUE(ValidatePlan(*d, *p, r->plan).valid);
    // Every child is served: at least make, put on a tray and serve each.
    EXPECT_GE(r->plan.size(), static_cast<size_t>(3 * children));
    // The anytime search stores g, but no per-state landmark record.
    EXPECT_LE(r->search.bytes_per_state, (r->num_facts + 7) / 8 + 16);
  }
}

TEST(PddlSearch, TheFfHeuristicSolvesTwelveBlocksWithinABudgetBlindSearchCannotMeet) {
  constexpr int64_t kBudget = 2000;
  for (uint32_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    Instance in = Blocks(12, seed);
    PlannerOptions o;
    o.limits.max_expansions = kBudget;
    o.search = "gbfs-ff";
    auto ff = Solve(in.domain, in.problem, o);
    ROAR_ASSERT_OK(ff);
    ASSERT_EQ(ff->status, SearchStatus::kSolved);
    EXPECT_LE(ff->search.expanded, kBudget);
    EXPECT_TRUE(ValidatePlan(in.domain, in.problem, ff->plan).valid);
    // The same loop without the heuristic's guidance runs out of budget.
    o.heuristic = "blind";
    auto blind = Solve(in.domain, in.problem, o);
    ROAR_ASSERT_OK(blind);
    EXPECT_EQ(blind->status, SearchStatus::kExpansionLimit);
    o.search = "astar";
    auto astar_blind = Solve(in.domain, in.problem, o);
    ROAR_ASSERT_OK(astar_blind);
    EXPECT_EQ(astar_blind->status, SearchStatus::kExpansionLimit);
  }
}

TEST(PddlSearch, AdmissibleHeuristicsAgreeWithBlindSearchOnTheOptimum) {
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE(seed);
    Instance in = Blocks(6, seed);
    PlannerOptions o;
    o.search = "astar";
    o.heuristic = "blind";
    auto blind = Solve(in.domain, in.problem, o);
    ROAR_ASSERT_OK(blind);
    ASSERT_EQ(blind->status, SearchStatus::kSolved);
    for (const std::string h : {"lmcut", "hmax"}) {
      o.heuristic = h;
      auto r = Solve(in.domain, in.problem, o);
      ROAR_ASSERT_OK(r);
      ASSERT_EQ(r->status, SearchStatus::kSolved);
      EXPECT_EQ(r->cost, blind->cost) << h;
      EXPECT_LE(r->search.expanded, blind->search.expanded) << h;
    }
  }
}

TEST(PddlSearch, TwentyBlocksAreSolvedByGreedySearch) {
  Instance in = Blocks(20, 7);
  PlannerResult r = SolveOrDie(in, "gbfs-ff");
  ASSERT_EQ(r.status, SearchStatus::kSolved);
  EXPECT_TRUE(ValidatePlan(in.domain, in.problem, r.plan).valid);
  // The packed state and its bookkeeping stay within ceil(F/8) + 16 bytes.
  EXPECT_LE(r.search.bytes_per_state, (r.num_facts + 7) / 8 + 16);
}

// A corridor c1-c2-c3 with a box in c2: the player can never reach c3.
constexpr const char* kStuck =
    "(define (problem stuck) (:domain sokoban-lite)\n"
    "  (:objects c1 c2 c3 - cell r l - direction)\n"
    "  (:init (player c1) (box c2) (adj c1 c2 r) (adj c2 c3 r) (adj c2 c1 l) (adj c3 c2 l))\n"
    "  (:goal (and (player c3) (not (box c3)))))\n";

TEST(PddlSearch, UnsolvableTasksEndWithNoPlan) {
  auto d = LoadDomain(DataFile("sokoban-domain.pddl"));
  ROAR_ASSERT_OK(d);
  auto p = ParseProblem(kStuck, "stuck.pddl", *d);
  ROAR_ASSERT_OK(p);
  for (const std::string search : {"gbfs-ff", "astar"}) {
    SCOPED_TRACE(search);
    PlannerOptions o;
    o.search = search;
    o.limits.time_seconds = 30;
    auto r = Solve(*d, *p, o);
    ROAR_ASSERT_OK(r);
    EXPECT_EQ(r->status, SearchStatus::kUnsolvable);
    EXPECT_TRUE(r->plan.empty());
  }
  // A goal the relaxation already rules out is "no plan" before any search.
  auto q = ParseProblem(
      "(define (problem q) (:domain sokoban-lite) (:objects c1 c2 - cell d - direction)\n"
      "  (:init (player c1) (adj c1 c2 d)) (:goal (box c2)))",
      "q.pddl", *d);
  ROAR_ASSERT_OK(q);
  auto r = Solve(*d, *q);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(r->status, SearchStatus::kUnsolvable);
  EXPECT_EQ(r->search.expanded, 0);
}

TEST(PddlSearch, LimitsEndTheSearchWithTheirStatus) {
  Instance in = Blocks(30, 3);
  PlannerOptions o;
  o.search = "astar";
  o.heuristic = "blind";
  o.limits.time_seconds = 0.2;
  auto timed = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(timed);
  EXPECT_EQ(timed->status, SearchStatus::kTimeLimit);

  o.limits = {};
  o.limits.max_memory_bytes = 1 << 20;
  auto memory = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(memory);
  EXPECT_EQ(memory->status, SearchStatus::kMemoryLimit);

  o.limits = {};
  std::stop_source stop;
  stop.request_stop();
  o.stop = stop.get_token();
  auto stopped = Solve(in.domain, in.problem, o);
  ROAR_ASSERT_OK(stopped);
  EXPECT_EQ(stopped->status, SearchStatus::kStopped);
}

TEST(PddlSearch, AlgorithmsAndHeuristicsAreRegisteredByName) {
  std::vector<std::string> names;
  for (const auto& [name, summary] : RegisteredSearches()) names.push_back(name);
  EXPECT_NE(std::find(names.begin(), names.end(), "gbfs-ff"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "astar"), names.end());
  EXPECT_EQ(MakeSearch("dijkstra").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(MakeSearch("astar", {"nope"}).status().code(), absl::StatusCode::kNotFound);
  // A* refuses an inadmissible heuristic rather than returning a non-optimal plan.
  Instance in = LoadInstance("blocksworld", "sussman");
  PlannerOptions o;
  o.search = "astar";
  o.heuristic = "ff";
  EXPECT_EQ(Solve(in.domain, in.problem, o).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(PddlSearch, DeleteThenAddKeepsAFactThatIsBothDeletedAndAdded) {
  auto d = ParseDomain(
      "(define (domain refresh) (:predicates (p ?x) (q ?x))\n"
      "  (:action touch :parameters (?x) :precondition (p ?x)\n"
      "    :effect (and (not (p ?x)) (p ?x) (q ?x))))",
      "refresh.pddl");
  ROAR_ASSERT_OK(d);
  auto p = ParseProblem(
      "(define (problem r) (:domain refresh) (:objects o) (:init (p o)) (:goal (and (p o) (q o))))",
      "r.pddl", *d);
  ROAR_ASSERT_OK(p);
  auto r = Solve(*d, *p);
  ROAR_ASSERT_OK(r);
  ASSERT_EQ(r->status, SearchStatus::kSolved);
  EXPECT_EQ(r->plan.size(), 1u);
  EXPECT_TRUE(ValidatePlan(*d, *p, r->plan).valid);
}

TEST(PddlSearch, DisjunctiveGoalPlansLeaveOutTheArtificialOperators) {
  auto d = ParseDomain(
      "(define (domain switches) (:predicates (on ?x) (off ?x))\n"
      "  (:action flip :parameters (?x) :precondition (off ?x) :effect (and (on ?x) (not (off "
      "?x)))))",
      "s.pddl");
  ROAR_ASSERT_OK(d);
  auto p = ParseProblem(
      "(define (problem p) (:domain switches) (:objects a b) (:init (off a) (off b))\n"
      "  (:goal (or (on a) (on b))))",
      "p.pddl", *d);
  ROAR_ASSERT_OK(p);
  for (const std::string search : {"gbfs-ff", "astar"}) {
    PlannerOptions o;
    o.search = search;
    auto r = Solve(*d, *p, o);
    ROAR_ASSERT_OK(r);
    ASSERT_EQ(r->status, SearchStatus::kSolved);
    ASSERT_EQ(r->plan.size(), 1u);
    EXPECT_EQ(r->plan[0].action, "flip");
    EXPECT_TRUE(ValidatePlan(*d, *p, r->plan).valid);
  }
}

}  // namespace
}  // namespace roar::planner
