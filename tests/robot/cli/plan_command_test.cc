// Tests of `roar-robot plan` and `roar-robot validate` as a user runs them.
#include <fstream>
#include <sstream>

#include "pddl_generators.h"
#include "roar_testing_core.h"

namespace roar::robot {
namespace {

using ::roar::testing::RunCommand;
using ::roar::testing::TempDir;

std::string Data(const std::string& name) { return std::string(ROAR_PDDL_DATA_DIR) + "/" + name; }

std::string Read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void Write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(PlanCommand, WritesAnIpcPlanThatValidates) {
  TempDir dir;
  auto plan = dir.path() / "plan.txt";
  auto r = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("blocksworld-domain.pddl"),
                       "--problem", Data("blocksworld-sussman.pddl"), "--plan-out", plan.string(),
                       "--search", "astar"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("plan found: length 6, cost 6 (unit cost)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("expanded"), std::string::npos);
  EXPECT_NE(r.out.find("time: parse"), std::string::npos);
  EXPECT_EQ(Read(plan),
            "(unstack c a)\n(put-down c)\n(pick-up b)\n(stack b c)\n(pick-up a)\n(stack a b)\n"
            "; cost = 6 (unit cost)\n");
  auto v = RunCommand({ROAR_ROBOT_BINARY, "validate", "--domain", Data("blocksworld-domain.pddl"),
                       "--problem", Data("blocksworld-sussman.pddl"), "--plan", plan.string()});
  EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
  EXPECT_EQ(v.out, "valid plan: 6 steps, cost 6\n");
}

TEST(PlanCommand, PrintsThePlanAndJson) {
  auto r = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("roads-domain.pddl"),
                       "--problem", Data("roads-diamond.pddl"), "--search", "astar"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("(drive a c)\n(drive c d)\n; cost = 4 (general cost)\n", 0), 0u) << r.out;
  auto j = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("roads-domain.pddl"),
                       "--problem", Data("roads-diamond.pddl"), "--search", "astar", "--json"});
  ASSERT_EQ(j.exit_code, 0) << j.err;
  EXPECT_NE(j.out.find("\"status\":\"solved\""), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"cost\":4"), std::string::npos);
  EXPECT_NE(j.out.find("\"plan\":[\"(drive a c)\",\"(drive c d)\"]"), std::string::npos);
}

TEST(PlanCommand, ExitCodesForNoPlanBadInputAndMissingFiles) {
  TempDir dir;
  auto stuck = dir.path() / "stuck.pddl";
  Write(stuck,
        "(define (problem stuck) (:domain sokoban-lite)\n"
        "  (:objects c1 c2 c3 - cell r - direction)\n"
        "  (:init (player c1) (box c2) (adj c1 c2 r) (adj c2 c3 r))\n"
        "  (:goal (player c3)))\n");
  auto r = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("sokoban-domain.pddl"),
                       "--problem", stuck.string()});
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("no plan: unsolvable"), std::string::npos) << r.out;

  auto bad = dir.path() / "bad.pddl";
  Write(bad,
        "(define (problem p) (:domain sokoban-lite)\n  (:objects c1 - cell)\n  (:init (player "
        "c9))\n  (:goal (player c1)))\n");
  r = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("sokoban-domain.pddl"), "--problem",
                  bad.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(bad.string() + ":3:18: undefined object 'c9'"), std::string::npos) << r.err;

  auto fluents = dir.path() / "fluents-domain.pddl";
  Write(fluents,
        "(define (domain fuel)\n  (:requirements :strips :fluents)\n  (:predicates (p)))\n");
  r = RunCommand(
      {ROAR_ROBOT_BINARY, "plan", "--domain", fluents.string(), "--problem", bad.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(fluents.string() + ":2:26: the requirement ':fluents' is not supported"),
            std::string::npos)
      << r.err;
  auto made_up = dir.path() / "made-up-domain.pddl";
  Write(made_up, "(define (domain m)\n  (:requirements :foo-bar)\n  (:predicates (p)))\n");
  r = RunCommand(
      {ROAR_ROBOT_BINARY, "plan", "--domain", made_up.string(), "--problem", bad.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(made_up.string() + ":2:18: unknown requirement ':foo-bar'"),
            std::string::npos)
      << r.err;

  r = RunCommand(
      {ROAR_ROBOT_BINARY, "plan", "--domain", "/nonexistent/d.pddl", "--problem", bad.string()});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  r = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("sokoban-domain.pddl")});
  EXPECT_EQ(r.exit_code, 2);
  r = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("sokoban-domain.pddl"), "--problem",
                  stuck.string(), "--search", "dfs"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown search 'dfs'"), std::string::npos) << r.err;
}

TEST(PlanCommand, LimitsEndWithNoPlan) {
  TempDir dir;
  auto problem = dir.path() / "blocks.pddl";
  Write(problem, roar::planner::testing::BlocksworldProblem(30, 3));
  auto r = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("blocksworld-domain.pddl"),
                       "--problem", problem.string(), "--search", "astar", "--heuristic", "blind",
                       "--time-limit", "0.3"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.out.find("no plan: time-limit"), std::string::npos) << r.out;
  r = RunCommand({ROAR_ROBOT_BINARY, "plan", "--domain", Data("blocksworld-domain.pddl"),
                  "--problem", problem.string(), "--max-expansions", "5", "--heuristic", "blind"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.out.find("no plan: expansion-limit"), std::string::npos) << r.out;
}

TEST(PlanCommand, ValidateNamesTheFailingStep) {
  TempDir dir;
  auto plan = dir.path() / "plan.txt";
  Write(plan, "(unstack c a)\n(stack c b)\n(pick-up b)\n");
  auto v = RunCommand({ROAR_ROBOT_BINARY, "validate", "--domain", Data("blocksworld-domain.pddl"),
                       "--problem", Data("blocksworld-sussman.pddl"), "--plan", plan.string()});
  EXPECT_EQ(v.exit_code, 1);
  EXPECT_EQ(v.out, "step 3 (pick-up b): precondition (clear b) is false\n");
}

}  // namespace
}  // namespace roar::robot
