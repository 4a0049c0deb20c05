// The paper's salad experiments end to end against a real server (embedded PostgreSQL) and the
// real MuJoCo simulation: plan with substitution, execute every step through the FSM, record the
// outcomes in ROAR as `execution` observations; a step disturbed in the simulation stops in
// Error and is no evidence; `roar-robot run` on top.
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "roar/client/client.h"
#include "roar/planner/parser.h"
#include "roar/robot/plan_execution.h"
#include "roar/robot/substitution.h"
#include "roar_testing.h"

namespace roar::robot {
namespace {
using roar::testing::SourcePath;

std::string SaladFile(const std::string& file) {
  return SourcePath("robot/scenarios/salad/" + file);
}

std::string Columns(const exec::ExecutionReport& r) {
  std::string s;
  for (const auto& c : r.columns) {
    s += std::to_string(c.column) + " " + exec::RelationsString(c.expected) + " " +
         exec::RelationsString(c.observed) + (c.matched ? "\n" : " MISMATCH\n");
  }
  return s + r.status.ToString();
}

const exec::ObjectState* Find(const std::vector<exec::ObjectState>& world, const std::string& n) {
  for (const auto& o : world) {
    if (o.name == n) return &o;
  }
  return nullptr;
}

int Contents(const exec::ObjectState& container, const std::string& name) {
  for (const auto& [n, k] : container.contents) {
    if (n == name) return k;
  }
  return 0;
}

// Count of `execution` observations behind ROAR's fact (object, action, role), and its score.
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

class SaladRun : public ::testing::Test {
 protected:
  void SetUp() override {
    server::ServerOptions options = roar::testing::ServerOptionsFor(roar::testing::FreshDatabase());
    if (lexicon_) options.lexicon.mode = server::LexiconMode::kWordNet;
    auto started = server::Server::Start(std::move(options));
    // Without WordNet (scripts/install-deps installs wordnet-base) the start fails, naming it.
    ROAR_ASSERT_OK(started);
    server_ = std::move(*started);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address(),
                                                     .deadline = std::chrono::seconds(10),
                                                     .max_attempts = 4,
                                                     .initial_backoff =
                                                         std::chrono::milliseconds(50)});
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
    auto lib = exec::ActionLibrary::Load();
    ROAR_ASSERT_OK(lib);
    library_ = std::make_unique<exec::ActionLibrary>(std::move(*lib));
  }

  // Plans the experiment with substitution (known facts only, unless `inferred`) and
  // executes the plan.
  PlanExecutionResult Run(const std::string& scene_file, PlanExecutionOptions options = {},
                          bool inferred = false) {
    auto scene = exec::LoadScene(SaladFile(scene_file));
    EXPECT_TRUE(scene.ok()) << scene.status();
    if (!scene.ok()) return {};
    SubstitutionOptions sub;
    sub.known_only = !inferred;
    auto planned = PlanWithSubstitution(domain_, affordances_, problem_, *scene, *client_, sub);
    EXPECT_TRUE(planned.ok()) << planned.status();
    if (!planned.ok()) return {};
    EXPECT_TRUE(planned->has_plan) << planned->explanation;
    plan_ = planned->plan;
    auto r = ExecutePlan(domain_, affordances_, planned->plan, *scene, *library_, client_.get(),
                         options);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : PlanExecutionResult{};
  }

  // Whether the server infers objects it has never observed (WordNet).
  bool lexicon_ = false;
  std::unique_ptr<server::Server> server_;
  std::unique_ptr<Client> client_;
  planner::Domain domain_;
  planner::Problem problem_;
  std::vector<std::string> affordances_;
  std::unique_ptr<exec::ActionLibrary> library_;
  std::vector<planner::PlanStep> plan_;
};

TEST(ReliedAffordances, AreTheAffordanceAtomsOfTheStepsPrecondition) {
  auto d = planner::LoadDomain(SaladFile("domain.pddl"));
  ROAR_ASSERT_OK(d);
  auto a = DeclaredAffordances(SaladFile("domain.pddl"), *d);
  ROAR_ASSERT_OK(a);
  std::vector<PredicateDefinition> defs = {
      {.name = "cutObj", .action = "cut", .role = "null"},
      {.name = "cutWith", .action = "cut", .role = "with"},
      {.name = "cutOn", .action = "cut", .role = "on"},
  };
  auto r = ReliedAffordances(
      *d, *a, defs, planner::PlanStep{.action = "cut", .args = {"banana", "knife", "board"}});
  ROAR_ASSERT_OK(r);
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ((*r)[0].object, "banana");
  EXPECT_EQ((*r)[0].predicate, "cutObj");
  EXPECT_EQ((*r)[1].object, "knife");
  EXPECT_EQ((*r)[1].role, "with");
  EXPECT_EQ((*r)[2].object, "board");
  EXPECT_EQ((*r)[2].action, "cut");
  // A predicate ROAR does not define, and an action the domain lacks.
  auto undefined = ReliedAffordances(
      *d, *a, defs, planner::PlanStep{.action = "stir", .args = {"bowl", "spoon"}});
  EXPECT_EQ(undefined.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(undefined.status().message().find("stirobj"), std::string::npos) << undefined.status();
  auto unknown =
      ReliedAffordances(*d, *a, defs, planner::PlanStep{.action = "juggle", .args = {"bowl"}});
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kInvalidArgument);
}

// Experiments 1-3 (Fig. 9, Fig. 10): every step executes with every SEC column observed; the
// bowl then holds the cut vegetable's pieces and the dressing's drops, and was stirred.
struct Experiment {
  const char* scene;
  const char* vegetable;
  const char* stirrer;
};

class Experiments : public SaladRun, public ::testing::WithParamInterface<Experiment> {};

TEST_P(Experiments, ExecuteToTheEndAndTheOutcomesReachRoar) {
  const Experiment& e = GetParam();
  Fact before = FactOf(*client_, e.stirrer, "stir", "with");
  PlanExecutionResult r = Run(e.scene);
  ASSERT_EQ(r.steps.size(), 5u);
  for (const auto& s : r.steps) {
    SCOPED_TRACE(s.step.ToString());
    EXPECT_TRUE(s.report.status.ok()) << Columns(s.report);
    EXPECT_EQ(s.report.final_state, exec::FsmState::kActionDone);
    EXPECT_TRUE(s.report.AllColumnsObserved()) << Columns(s.report);
    EXPECT_TRUE(s.recorded);
    EXPECT_EQ(s.recorded_score, 1.0);
    EXPECT_FALSE(s.relied.empty());
  }
  ASSERT_TRUE(r.completed);
  const exec::ObjectState* veg = Find(r.world, e.vegetable);
  const exec::ObjectState* bowl = Find(r.world, "bowl");
  const exec::ObjectState* dressing = Find(r.world, "dressing");
  ASSERT_NE(veg, nullptr);
  ASSERT_NE(bowl, nullptr);
  ASSERT_NE(dressing, nullptr);
  EXPECT_GE(veg->pieces, 3) << "cut: the welded segments came apart";
  EXPECT_EQ(Contents(*bowl, e.vegetable), veg->pieces) << exec::DescribeWorld(r.world);
  EXPECT_GE(Contents(*bowl, "dressing"), dressing->pieces / 2) << exec::DescribeWorld(r.world);
  // The stir step: a periodic motion of the right tool inside the bowl.
  const StepOutcome& stir = r.steps.back();
  ASSERT_EQ(stir.step.action, "stir");
  EXPECT_EQ(stir.step.args, (std::vector<std::string>{"bowl", e.stirrer}));
  exec::StirringMeasure m = exec::MeasureStirring(stir.report);
  EXPECT_GE(m.revolutions, 1.0);
  // Loops of a few millimetres (the salad holds the spoon back) to centimetres, inside the bowl.
  EXPECT_GT(m.radius, 0.002);
  EXPECT_LT(m.radius, 0.1);
  // In touch with the salad nearly always (pieces pushed aside part contact for moments).
  EXPECT_GE(m.touching_fraction, 0.8);
  // What the robot did reached ROAR: one more execution observation behind stirWith(stirrer).
  ASSERT_TRUE(roar::testing::WaitFor([&] {
    return FactOf(*client_, e.stirrer, "stir", "with").execution == before.execution + 1;
  })) << e.stirrer;
}

INSTANTIATE_TEST_SUITE_P(Salad, Experiments,
                         ::testing::Values(Experiment{"experiment1.scene.json", "cucumber", "spoon"},
                                           Experiment{"experiment2.scene.json", "banana", "spoon"},
                                           Experiment{"experiment3.scene.json", "cucumber",
                                                      "knife"}),
                         [](const auto& info) { return "Experiment" + std::to_string(info.index + 1); });

// A pumpkin ROAR has never observed, in the cucumber's place: planned by lexical inference
// (from the cucumber and the carrot), executed to the end in the simulation (with a cucumber's
// body), and what the robot did becomes evidence: the pumpkin's facts replace the inference.
class SaladRunWithLexicon : public SaladRun {
 protected:
  SaladRunWithLexicon() { lexicon_ = true; }
};

TEST_F(SaladRunWithLexicon, ThePumpkinIsCutInTheCucumbersPlaceAndBecomesKnown) {
  auto inferred = client_->GetAffordances("pumpkin");
  ROAR_ASSERT_OK(inferred);
  ASSERT_GT(inferred->affordances_size(), 0);
  EXPECT_EQ(inferred->affordances(0).lexical_sense(), "pumpkin.n.02");
  PlanExecutionResult r = Run("pumpkin.scene.json", {}, /*inferred=*/true);
  ASSERT_EQ(r.steps.size(), 5u);
  bool cut = false;
  for (const auto& step : plan_) cut |= step.ToString() == "(cut pumpkin knife board)";
  EXPECT_TRUE(cut) << "the pumpkin is cut in the cucumber's place";
  for (const auto& s : r.steps) {
    SCOPED_TRACE(s.step.ToString());
    EXPECT_TRUE(s.report.status.ok()) << Columns(s.report);
    EXPECT_TRUE(s.recorded);
  }
  ASSERT_TRUE(r.completed);
  const exec::ObjectState* pumpkin = Find(r.world, "pumpkin");
  const exec::ObjectState* bowl = Find(r.world, "bowl");
  ASSERT_NE(pumpkin, nullptr);
  ASSERT_NE(bowl, nullptr);
  EXPECT_GE(pumpkin->pieces, 3);
  EXPECT_EQ(Contents(*bowl, "pumpkin"), pumpkin->pieces) << exec::DescribeWorld(r.world);
  ASSERT_TRUE(roar::testing::WaitFor(
      [&] { return FactOf(*client_, "pumpkin", "cut", "null").execution == 1; }));
  auto known = client_->GetAffordances("pumpkin");
  ROAR_ASSERT_OK(known);
  for (const auto& a : known->affordances()) {
    if (a.action() != "cut" || a.role() != "null") continue;
    EXPECT_EQ(a.provenance(), v1::PROVENANCE_KNOWN);
    EXPECT_TRUE(a.lexical_sense().empty());
    EXPECT_GE(a.confidence(), 0.5);
  }
}

// The cucumber is pushed off the table while the hand approaches it: pick_place stops in Error,
// nothing after it runs, and the failure is classified as the world changing by itself — an
// execution event, not evidence that the cucumber cannot be picked: ROAR records nothing.
TEST_F(SaladRun, AStepDisturbedInTheSimulationStopsInErrorAndIsNoEvidence) {
  Fact before = FactOf(*client_, "cucumber", "pick place", "null");
  ASSERT_GT(before.score, 0.9);
  PlanExecutionOptions options;
  options.arm.disturbances.push_back(
      {.object = "cucumber", .force = {5, 0, 0}, .start = 1.0, .duration = 0.15});
  PlanExecutionResult r = Run("experiment1.scene.json", options);
  ASSERT_EQ(r.steps.size(), 1u) << "execution stops at the failed step";
  EXPECT_FALSE(r.completed);
  const StepOutcome& s = r.steps[0];
  EXPECT_EQ(s.step.action, "pick_place");
  EXPECT_EQ(s.report.final_state, exec::FsmState::kError);
  EXPECT_EQ(s.report.status.code(), absl::StatusCode::kAborted) << s.report.status;
  EXPECT_EQ(s.failure.kind, FailureKind::kUnexpectedState) << s.failure.cause;
  EXPECT_EQ(r.failure.kind, FailureKind::kUnexpectedState);
  EXPECT_NE(s.failure.cause.find("while the step was not changing it (during approach)"),
            std::string::npos)
      << s.failure.cause;
  EXPECT_FALSE(s.relied.empty());
  EXPECT_TRUE(s.evidence.empty());
  EXPECT_FALSE(s.recorded);
  Fact after = FactOf(*client_, "cucumber", "pick place", "null");
  EXPECT_EQ(after.execution, 0);
  EXPECT_EQ(after.score, before.score);
}

// `roar-robot run` prints every step's SEC columns expected and observed, and with --json the
// same as one object; bad input names the file.
TEST_F(SaladRun, TheRunCommandExecutesExperiment3AndReportsEveryColumn) {
  auto r = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "run", "--domain", SaladFile("domain.pddl"), "--problem",
       SaladFile("problem.pddl"), "--scene", SaladFile("experiment3.scene.json"), "--server",
       server_->address(), "--known-only", "--json"},
      std::chrono::seconds(120));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "done");
  EXPECT_EQ(j["substitutions"][0]["missing"], "spoon");
  EXPECT_EQ(j["substitutions"][0]["chosen"], "knife");
  ASSERT_EQ(j["steps"].size(), 5u);
  for (const auto& s : j["steps"]) {
    EXPECT_EQ(s["state"], "ActionDone") << s["step"];
    for (const auto& c : s["columns"]) EXPECT_TRUE(c["matched"].get<bool>()) << s["step"];
    EXPECT_TRUE(s["recorded"].get<bool>());
  }
  EXPECT_EQ(j["steps"][4]["step"], "stir(bowl,knife)");
  // One attempt; the goal checked against the world holds.
  EXPECT_EQ(j["attempts"].size(), 1u);
  EXPECT_TRUE(j["goal"]["holds"].get<bool>()) << j["goal"];
  EXPECT_EQ(j["goal"]["false"].size(), 0u);
  EXPECT_NE(j["steps"][1]["provenance"].get<std::string>().find(" attempt 1 step 2/5 "),
            std::string::npos)
      << j["steps"][1]["provenance"];
  EXPECT_GE(j["steps"][4]["stirring"]["revolutions"].get<double>(), 1.0);

  auto help = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "run", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--snapshots"), std::string::npos) << help.out;
  auto missing = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "run", "--domain", SaladFile("domain.pddl"), "--problem",
       SaladFile("problem.pddl"), "--scene", "/nonexistent/x.scene.json", "--server",
       server_->address()});
  EXPECT_EQ(missing.exit_code, 3) << missing.err;
  EXPECT_NE(missing.err.find("/nonexistent/x.scene.json"), std::string::npos) << missing.err;
}

// `roar-robot run` on a fault scene: the disagreement between problem and scene, the cucumber
// left out before anything moves, no plan and the goal's false parts; a bad state mapping is an
// input error naming the file and the field.
TEST_F(SaladRun, TheRunCommandReportsTheSceneAgainstTheProblemAndTheGoal) {
  auto r = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "run", "--domain", SaladFile("domain.pddl"), "--problem",
       SaladFile("problem.pddl"), "--scene", SaladFile("fault-floor-alone.scene.json"), "--server",
       server_->address(), "--known-only"},
      std::chrono::seconds(120));
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("scene: problem says (on cucumber table); the scene has the cucumber on "
                       "the floor at (0.30, -0.90, 0.02)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("left out: cucumber (unreachable: out of reach"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("no plan: cucumber is missing and no scene object holds"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("goal (and (cut cucumber) (in dressing bowl) (in cucumber bowl) (stirred "
                       "bowl)): false: (cut cucumber)"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("step 1/"), std::string::npos) << "nothing moved: " << r.out;

  roar::testing::TempDir dir;
  std::string bad = (dir.path() / "state.json").string();
  {
    std::ofstream out(bad);
    out << R"({"predicates": {"free": {"percept": "inside"}}})";
  }
  auto b = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "run", "--domain", SaladFile("domain.pddl"), "--problem",
       SaladFile("problem.pddl"), "--scene", SaladFile("experiment1.scene.json"), "--server",
       server_->address(), "--state", bad});
  EXPECT_EQ(b.exit_code, 2) << b.out << b.err;
  EXPECT_NE(b.err.find(bad + ": predicates.free.percept: inside takes 2 objects, free takes 1"),
            std::string::npos)
      << b.err;
  auto attempts = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "run", "--domain", SaladFile("domain.pddl"), "--problem",
       SaladFile("problem.pddl"), "--scene", SaladFile("experiment1.scene.json"), "--server",
       server_->address(), "--max-attempts", "0"});
  EXPECT_EQ(attempts.exit_code, 2) << attempts.err;
}

// `roar-robot run --video` films every step into one file; a path that cannot be written stops
// the run before anything is planned, executed or recorded.
TEST_F(SaladRun, TheRunCommandFilmsTheRunIntoOneVideo) {
  roar::testing::TempDir dir;
  std::string video = (dir.path() / "experiment3.mp4").string();
  auto r = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "run", "--domain", SaladFile("domain.pddl"), "--problem",
       SaladFile("problem.pddl"), "--scene", SaladFile("experiment3.scene.json"), "--server",
       server_->address(), "--known-only", "--no-record", "--json", "--video", video, "--video-fps",
       "10", "--video-size", "320x240"},
      std::chrono::seconds(300));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "done");
  std::string summary = j["video"]["summary"];
  EXPECT_NE(summary.find("at 10 fps (320x240, libx264)"), std::string::npos) << summary;
  // One frame per 0.1 s of the simulated run (all five steps), plus the one-second ending.
  int frames = std::stoi(summary.substr(summary.find(": ") + 2));
  double simulated = j["simulated_seconds"];
  EXPECT_NEAR(frames, 10 * simulated + 10, 0.05 * 10 * simulated) << summary;
  std::ifstream in(video, std::ios::binary);
  std::string head(12, '\0');
  in.read(head.data(), 12);
  EXPECT_EQ(head.substr(4, 4), "ftyp") << "an MP4 file";
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()),
                          std::filesystem::directory_iterator()),
            1)
      << "no temporary file left";

  std::string unwritable = (dir.path() / "no" / "such" / "dir" / "run.mp4").string();
  auto bad = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "run", "--domain", SaladFile("domain.pddl"), "--problem",
       SaladFile("problem.pddl"), "--scene", SaladFile("experiment3.scene.json"), "--server",
       server_->address(), "--video", unwritable});
  EXPECT_EQ(bad.exit_code, 2) << bad.out << bad.err;
  EXPECT_NE(bad.err.find("roar-robot run: cannot write video '" + unwritable + "'"),
            std::string::npos)
      << bad.err;
  EXPECT_EQ(bad.out, "") << "nothing planned or executed";
  EXPECT_EQ(FactOf(*client_, "knife", "stir", "with").execution, 0) << "nothing recorded";
}

}  // namespace
}  // namespace roar::robot
