// The closed loop against a real server (embedded PostgreSQL) on the real MuJoCo simulation,
// with the fault scenes of robot/scenarios/salad/: an unreachable cucumber is caught before
// anything moves and the banana takes its place (or the run stops, saying why); a blunt knife
// fails to cut, ROAR records knife cutWith 0 with the attempt, and the cleaver makes the salad;
// a slipping grasp is retried without evidence; displaced objects shorten the plan. After every
// run the goal is checked against the world.
#include "roar/robot/closed_loop.h"

#include <nlohmann/json.hpp>

#include "roar/client/client.h"
#include "roar/planner/parser.h"
#include "roar_testing.h"

namespace roar::robot {
namespace {
using roar::testing::SourcePath;

std::string SaladFile(const std::string& file) {
  return SourcePath("robot/scenarios/salad/" + file);
}

// Number of `execution` observations behind ROAR's (object, action, role), and its score.
struct Fact {
  int execution = 0;
  double score = -1;
};
Fact FactOf(Client& client, const std::string& object, const std::string& action,
            const std::string& role) {
  Fact f;
  auto r = client.GetAffordances(object, true);
  if (!r.ok()) return f;
  for (const auto& a : r->affordances()) {
    if (a.action() != action || a.role() != role) continue;
    f.score = a.score();
    for (const auto& s : a.evidence().sources()) {
      if (s.source() == v1::SOURCE_EXECUTION) f.execution = static_cast<int>(s.count());
    }
  }
  return f;
}

std::string Describe(const TaskResult& r) {
  std::string out = r.account + "\n";
  for (const auto& a : r.attempts) {
    out += "attempt " + std::to_string(a.number) + ": " + a.grounding + a.explanation + "\n";
    for (const auto& e : a.excluded) out += "  left out " + e.object + ": " + e.reason + "\n";
    for (const auto& s : a.steps) {
      out += "  " + s.step.ToString() + " " + s.report.status.ToString() + "\n";
    }
    out += "  failure " + std::string(FailureKindName(a.failure.kind)) + ": " + a.failure.cause +
           "\n  recovery " + a.recovery + "\n";
  }
  return out;
}

class ClosedLoop : public ::testing::Test {
 protected:
  void SetUp() override {
    conninfo_ = roar::testing::FreshDatabase();
    server_ = roar::testing::StartServer(conninfo_);
    ASSERT_NE(server_, nullptr);
    client_ =
        std::make_unique<Client>(ClientOptions{.address = server_->address(),
                                               .deadline = std::chrono::seconds(10),
                                               .max_attempts = 4,
                                               .initial_backoff = std::chrono::milliseconds(50)});
    ROAR_ASSERT_OK(roar::testing::ImportKnowledge(*client_, SaladFile("knowledge.csv")));
    auto d = planner::LoadDomain(SaladFile("domain.pddl"));
    ROAR_ASSERT_OK(d);
    domain_ = std::move(*d);
    auto p = planner::LoadProblem(SaladFile("problem.pddl"), domain_);
    ROAR_ASSERT_OK(p);
    problem_ = std::move(*p);
    auto a = DeclaredAffordances(SaladFile("domain.pddl"), domain_);
    ROAR_ASSERT_OK(a);
    affordances_ = std::move(*a);
    auto m = LoadStateMapping(SaladFile("state.json"), domain_);
    ROAR_ASSERT_OK(m);
    mapping_ = std::move(*m);
    auto lib = exec::ActionLibrary::Load();
    ROAR_ASSERT_OK(lib);
    library_ = std::make_unique<exec::ActionLibrary>(std::move(*lib));
  }

  TaskResult Run(const std::string& scene_file) {
    auto scene = exec::LoadScene(SaladFile(scene_file));
    EXPECT_TRUE(scene.ok()) << scene.status();
    if (!scene.ok()) return {};
    TaskOptions options;
    options.substitution.known_only = true;
    auto r =
        RunTask(domain_, affordances_, problem_, *scene, mapping_, *library_, *client_, options);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : TaskResult{};
  }

  // The execution observations of `object` as "score request_id" lines, oldest first.
  std::string ExecutionRows(const std::string& object) {
    auto r = roar::testing::Psql(
        conninfo_,
        "SELECT score || ' ' || action || '/' || role || ' ' || request_id FROM "
        "roar.observations WHERE source = 'execution' AND object = '" +
            object + "' ORDER BY id");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.out;
  }

  std::string conninfo_;
  std::unique_ptr<server::Server> server_;
  std::unique_ptr<Client> client_;
  planner::Domain domain_;
  planner::Problem problem_;
  std::vector<std::string> affordances_;
  StateMapping mapping_;
  std::unique_ptr<exec::ActionLibrary> library_;
};

bool Excluded(const Attempt& a, const std::string& object, const std::string& why) {
  for (const auto& e : a.excluded) {
    if (e.object == object && e.reason.find(why) != std::string::npos) return true;
  }
  return false;
}

// The cucumber lies on the floor: the scene disagrees with the problem, the cucumber is out of
// reach before anything moves, and the banana is cut instead; the cucumber gets no evidence.
TEST_F(ClosedLoop, ACucumberOnTheFloorIsCaughtBeforeMovingAndTheBananaIsUsed) {
  TaskResult r = Run("fault-floor.scene.json");
  ASSERT_FALSE(r.attempts.empty());
  const Attempt& a = r.attempts[0];
  bool reported = false;
  for (const auto& d : a.disagreements) {
    reported = reported || d.message.find(
                               "problem says (on cucumber table); the scene has the cucumber on "
                               "the floor") != std::string::npos;
  }
  EXPECT_TRUE(reported);
  EXPECT_TRUE(Excluded(a, "cucumber", "out of reach")) << Describe(r);
  ASSERT_EQ(a.planning.substitutions.size(), 1u) << Describe(r);
  EXPECT_EQ(a.planning.substitutions[0].missing, "cucumber");
  EXPECT_EQ(a.planning.substitutions[0].chosen, "banana");
  EXPECT_EQ(r.attempts.size(), 1u) << Describe(r);
  for (const auto& s : a.steps) {
    EXPECT_TRUE(s.report.status.ok()) << Describe(r);
    for (const auto& arg : s.step.args) EXPECT_NE(arg, "cucumber");
  }
  EXPECT_TRUE(r.executed) << Describe(r);
  EXPECT_TRUE(r.goal_holds) << Describe(r);
  EXPECT_TRUE(r.false_goal.empty());
  EXPECT_NE(r.goal.find("(in banana bowl)"), std::string::npos) << r.goal;
  EXPECT_EQ(FactOf(*client_, "cucumber", "pick place", "null").execution, 0);
  ASSERT_TRUE(roar::testing::WaitFor(
      [&] { return FactOf(*client_, "banana", "cut", "null").execution == 1; }));
}

// Out of reach with nothing to replace it: no step moves, the run stops and says why.
TEST_F(ClosedLoop, AnUnreachableCucumberWithoutSubstituteStopsWithTheReason) {
  TaskResult r = Run("fault-out-of-reach-alone.scene.json");
  ASSERT_EQ(r.attempts.size(), 1u) << Describe(r);
  EXPECT_FALSE(r.attempts[0].has_plan);
  EXPECT_TRUE(r.attempts[0].steps.empty()) << "nothing moved";
  EXPECT_FALSE(r.goal_holds);
  EXPECT_NE(r.account.find("no plan"), std::string::npos) << r.account;
  EXPECT_NE(r.account.find("cucumber"), std::string::npos) << r.account;
  EXPECT_NE(r.account.find("out of reach"), std::string::npos) << r.account;
  EXPECT_FALSE(r.false_goal.empty()) << "the report names the goal's false parts";
  EXPECT_EQ(ExecutionRows("cucumber"), "") << "a kinematic failure is no evidence";
}

// The blunt knife does not cut: the tool is blamed (knife cutWith 0, recorded with the attempt
// and the step in its provenance), nothing else gets a 0, and the cleaver makes the salad.
TEST_F(ClosedLoop, ABluntKnifeIsRecordedAsNotCuttingAndTheCleaverMakesTheSalad) {
  Fact before = FactOf(*client_, "knife", "cut", "with");
  TaskResult r = Run("fault-blunt-knife.scene.json");
  ASSERT_GE(r.attempts.size(), 2u) << Describe(r);
  const Attempt& first = r.attempts[0];
  ASSERT_FALSE(first.steps.empty());
  const StepOutcome& cut = first.steps.back();
  EXPECT_EQ(cut.step.ToString(), "(cut cucumber knife board)") << Describe(r);
  EXPECT_EQ(first.failure.kind, FailureKind::kToolFailed) << Describe(r);
  EXPECT_EQ(first.failure.object, "knife");
  ASSERT_EQ(cut.evidence.size(), 1u);
  EXPECT_EQ(cut.evidence[0].predicate, "cutWith");
  EXPECT_EQ(cut.recorded_score, 0.0);
  const Attempt& second = r.attempts[1];
  EXPECT_TRUE(Excluded(second, "knife", "did not work")) << Describe(r);
  bool cleaver = false;
  for (const auto& s : second.steps)
    cleaver = cleaver || s.step.ToString() == "(cut cucumber cleaver board)";
  EXPECT_TRUE(cleaver) << Describe(r);
  EXPECT_LE(r.attempts.size(), 3u);
  EXPECT_TRUE(r.goal_holds) << Describe(r);
  ASSERT_TRUE(roar::testing::WaitFor(
      [&] { return FactOf(*client_, "knife", "cut", "with").execution == 1; }));
  EXPECT_LT(FactOf(*client_, "knife", "cut", "with").score, before.score);
  // In the database: one 0 for the knife's cutWith, with the attempt, the step and the action.
  std::string rows = ExecutionRows("knife");
  EXPECT_NE(rows.find("0 cut/with roar-robot run "), std::string::npos) << rows;
  EXPECT_NE(rows.find(" attempt 1 step 2/5 cut(cucumber,knife,board)"), std::string::npos) << rows;
  // The cucumber and the board did their part: no 0 for them.
  EXPECT_EQ(ExecutionRows("cucumber").find("\n0 "), std::string::npos) << ExecutionRows("cucumber");
  EXPECT_EQ(ExecutionRows("cucumber").rfind("0 ", 0), std::string::npos);
  EXPECT_NE(ExecutionRows("cleaver").find("1 cut/with roar-robot run "), std::string::npos);
  EXPECT_NE(ExecutionRows("cleaver").find(" attempt 2 "), std::string::npos);
}

// The blunt knife alone: the cut fails, is recorded, and the run gives up within 3 attempts.
TEST_F(ClosedLoop, ABluntKnifeWithoutSubstituteGivesUpWithinThreeAttempts) {
  TaskResult r = Run("fault-blunt-knife-alone.scene.json");
  ASSERT_GE(r.attempts.size(), 1u) << Describe(r);
  EXPECT_LE(r.attempts.size(), 3u) << Describe(r);
  EXPECT_EQ(r.attempts[0].failure.kind, FailureKind::kToolFailed) << Describe(r);
  EXPECT_FALSE(r.goal_holds);
  EXPECT_NE(r.account.find("knife"), std::string::npos) << r.account;
  EXPECT_NE(std::find(r.false_goal.begin(), r.false_goal.end(), "(cut cucumber)"),
            r.false_goal.end())
      << r.account;
  ASSERT_TRUE(roar::testing::WaitFor(
      [&] { return FactOf(*client_, "knife", "cut", "with").execution == 1; }));
}

// The first grasp of the cucumber slips: a lost grasp, retried from where the cucumber fell,
// and no evidence against the cucumber.
TEST_F(ClosedLoop, ASlippingGraspIsRetriedWithoutEvidence) {
  TaskResult r = Run("fault-slip.scene.json");
  ASSERT_GE(r.attempts.size(), 2u) << Describe(r);
  EXPECT_EQ(r.attempts[0].failure.kind, FailureKind::kLostGrasp) << Describe(r);
  EXPECT_EQ(r.attempts[0].failure.object, "cucumber");
  EXPECT_TRUE(r.attempts[0].steps.back().evidence.empty());
  EXPECT_TRUE(r.goal_holds) << Describe(r);
  EXPECT_EQ(ExecutionRows("cucumber").find("0 pick place"), std::string::npos)
      << ExecutionRows("cucumber");
}

// Displaced objects make the plan shorter: the cucumber already on the board needs no
// pick_place, the dressing already in the bowl no pour.
TEST_F(ClosedLoop, ThePlanStartsFromTheWorldAsItIs) {
  TaskResult board = Run("fault-on-board.scene.json");
  ASSERT_EQ(board.attempts.size(), 1u) << Describe(board);
  for (const auto& s : board.attempts[0].plan) EXPECT_NE(s.action, "pick_place") << Describe(board);
  EXPECT_TRUE(board.goal_holds) << Describe(board);
  TaskResult bowl = Run("fault-dressing-in-bowl.scene.json");
  ASSERT_EQ(bowl.attempts.size(), 1u) << Describe(bowl);
  for (const auto& s : bowl.attempts[0].plan) EXPECT_NE(s.action, "pour") << Describe(bowl);
  EXPECT_TRUE(bowl.goal_holds) << Describe(bowl);
}

}  // namespace
}  // namespace roar::robot
