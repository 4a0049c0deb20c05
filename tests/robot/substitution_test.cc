// Object substitution (Alg. 1) against a real server loaded with the salad
// scenario's knowledge: the paper's experiments and what it leaves out.
#include "roar/robot/substitution.h"

#include <set>

#include "roar/client/client.h"
#include "roar/robot/pddl/parser.h"
#include "roar/robot/pddl/problem_edit.h"
#include "roar/robot/pddl/validator.h"
#include "roar_testing.h"

namespace roar::robot {
namespace {
using roar::testing::SourcePath;

std::string SaladFile(const std::string& file) {
  return SourcePath("robot/scenarios/salad/" + file);
}

std::set<std::string> Steps(const std::vector<pddl::PlanStep>& plan) {
  std::set<std::string> out;
  for (const auto& s : plan) out.insert(s.ToString());
  return out;
}

class Salad : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {}
  void SetUp() override {
    server_ = roar::testing::StartServer();
    ASSERT_NE(server_, nullptr);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
    ROAR_ASSERT_OK(roar::testing::ImportKnowledge(*client_, SaladFile("knowledge.csv")));
    auto d = pddl::LoadDomain(SaladFile("domain.pddl"));
    ROAR_ASSERT_OK(d);
    domain_ = std::move(*d);
    auto p = pddl::LoadProblem(SaladFile("problem.pddl"), domain_);
    ROAR_ASSERT_OK(p);
    problem_ = std::move(*p);
    auto a = DeclaredAffordances(SaladFile("domain.pddl"), domain_);
    ROAR_ASSERT_OK(a);
    affordances_ = std::move(*a);
  }

  SubstitutionResult Run(const std::string& scene_file, const pddl::Problem* problem = nullptr) {
    auto scene = LoadScene(SaladFile(scene_file));
    EXPECT_TRUE(scene.ok()) << scene.status();
    return Run(*scene, problem);
  }
  SubstitutionResult Run(const Scene& scene, const pddl::Problem* problem = nullptr) {
    SubstitutionOptions options;
    options.known_only = true;  // inferred relations off unless a test says so
    auto r = PlanWithSubstitution(domain_, affordances_, problem ? *problem : problem_, scene,
                                  *client_, options);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : SubstitutionResult{};
  }
  void Observe(const std::string& object, const std::string& action, const std::string& role,
               double weight) {
    v1::ObserveRequest req;
    auto* o = req.add_observations();
    o->set_object(object);
    o->set_action(action);
    o->set_role(role);
    o->set_score(1);
    o->set_weight(weight);
    o->set_source(v1::SOURCE_EXECUTION);
    ROAR_ASSERT_OK(client_->Observe(req));
  }

  std::unique_ptr<server::Server> server_;
  std::unique_ptr<Client> client_;
  pddl::Domain domain_;
  pddl::Problem problem_;
  std::vector<std::string> affordances_;
};

TEST_F(Salad, TheDomainDeclaresItsAffordancesAndTheProblemListsNone) {
  EXPECT_EQ(affordances_.size(), 14u);
  EXPECT_NE(std::find(affordances_.begin(), affordances_.end(), "cutWith"), affordances_.end());
  EXPECT_TRUE(AffordanceAtomsIn(domain_, problem_, affordances_).empty())
      << "the prototypical problem's affordance facts come from ROAR";
}

TEST_F(Salad, Experiment1AllObjectsPresentGivesThePapersPlan) {
  SubstitutionResult r = Run("experiment1.scene.json");
  ASSERT_TRUE(r.has_plan) << r.explanation;
  EXPECT_TRUE(r.missing.empty());
  EXPECT_EQ(Steps(r.plan),
            (std::set<std::string>{"(pick_place cucumber hand table board)",
                                   "(cut cucumber knife board)", "(pour dressing hand bottle bowl)",
                                   "(drop cucumber hand board bowl)", "(stir bowl spoon)"}));
  EXPECT_TRUE(pddl::ValidatePlan(domain_, r.problem, r.plan).valid);
}

TEST_F(Salad, Experiment2TheBananaReplacesTheCucumber) {
  SubstitutionResult r = Run("experiment2.scene.json");
  ASSERT_TRUE(r.has_plan) << r.explanation;
  EXPECT_EQ(r.missing, (std::vector<std::string>{"cucumber"}));
  ASSERT_EQ(r.substitutions.size(), 1u);
  const Substitution& s = r.substitutions[0];
  EXPECT_EQ(s.chosen, "banana");
  EXPECT_EQ(std::set<std::string>(s.required.begin(), s.required.end()),
            (std::set<std::string>{"PPObj", "cutObj", "dropObj"}));
  EXPECT_EQ(s.used_by.size(), 3u) << "pick_place, cut and drop";
  ASSERT_FALSE(s.candidates.empty());
  EXPECT_EQ(s.candidates[0].evidence.size(), 3u) << "ROAR's evidence per predicate";
  EXPECT_EQ(Steps(r.plan),
            (std::set<std::string>{"(pick_place banana hand table board)",
                                   "(cut banana knife board)", "(pour dressing hand bottle bowl)",
                                   "(drop banana hand board bowl)", "(stir bowl spoon)"}));
  EXPECT_TRUE(pddl::ValidatePlan(domain_, r.problem, r.plan).valid);
}

TEST_F(Salad, Experiment3TheKnifeReplacesTheSpoonInStir) {
  SubstitutionResult r = Run("experiment3.scene.json");
  ASSERT_TRUE(r.has_plan) << r.explanation;
  EXPECT_EQ(r.missing, (std::vector<std::string>{"spoon"}));
  ASSERT_EQ(r.substitutions.size(), 1u);
  EXPECT_EQ(r.substitutions[0].required, (std::vector<std::string>{"stirWith"}));
  EXPECT_EQ(r.substitutions[0].chosen, "knife");
  EXPECT_EQ(Steps(r.plan).count("(stir bowl knife)"), 1u);
  EXPECT_EQ(Steps(r.plan).count("(cut cucumber knife board)"), 1u) << "the knife still cuts";
  EXPECT_TRUE(pddl::ValidatePlan(domain_, r.problem, r.plan).valid);
}

TEST_F(Salad, Experiment4WithoutKnifeOrCleaverThereIsNoPlanAndItSaysWhy) {
  SubstitutionResult r = Run("experiment4.scene.json");
  EXPECT_FALSE(r.has_plan);
  EXPECT_EQ(r.missing, (std::vector<std::string>{"knife"}));
  EXPECT_NE(r.explanation.find("knife"), std::string::npos) << r.explanation;
  EXPECT_NE(r.explanation.find("no scene object holds cutWith"), std::string::npos)
      << r.explanation;
}

TEST_F(Salad, KnowledgeLearnedLaterMakesAnImpossibleSubstitutionSucceed) {
  auto scene = LoadScene(SaladFile("experiment4.scene.json"));
  ROAR_ASSERT_OK(scene);
  scene->objects.push_back(SceneObject{.name = "scissors", .category = "scissors", .pose = {}, .attributes = {}});
  EXPECT_FALSE(Run(*scene).has_plan);
  // A robot learns by doing that scissors cut; nothing is restarted.
  Observe("scissors", "cut", "with", 1.0);
  ASSERT_TRUE(roar::testing::WaitFor([&] { return client_->GetAffordances("scissors").ok(); }));
  SubstitutionResult r = Run(*scene);
  ASSERT_TRUE(r.has_plan) << r.explanation;
  EXPECT_EQ(r.substitutions[0].chosen, "scissors");
  EXPECT_EQ(Steps(r.plan).count("(cut cucumber scissors board)"), 1u);
}

TEST_F(Salad, TheBetterRankedCandidateIsTakenAndTheOtherWhenTheFirstBreaksThePlan) {
  // More evidence for the carrot ranks it above the banana.
  Observe("carrot", "cut", "null", 2.0);
  ASSERT_TRUE(roar::testing::WaitFor([&] {
    v1::ScoreRelationsRequest req;
    auto* c = req.add_cells();
    c->set_object("carrot");
    c->set_action("cut");
    c->set_role("null");
    auto s = client_->ScoreRelations(req);
    return s.ok() && s->scores(0).confidence() > 0.6;
  }));
  SubstitutionResult r = Run("two-candidates.scene.json");
  ASSERT_TRUE(r.has_plan) << r.explanation;
  const Substitution& s = r.substitutions[0];
  ASSERT_EQ(s.candidates.size(), 2u);
  EXPECT_EQ(s.candidates[0].object, "carrot");
  EXPECT_GT(s.candidates[0].rank, s.candidates[1].rank);
  EXPECT_EQ(s.chosen, "carrot");
  // A problem in which the carrot is declared as something else (a hand):
  // the plan with the carrot breaks, and the banana is taken instead.
  pddl::Problem odd = problem_;
  ROAR_ASSERT_OK(pddl::AddObject(domain_, &odd, "carrot", "hand"));
  SubstitutionResult fallback = Run("two-candidates.scene.json", &odd);
  ASSERT_TRUE(fallback.has_plan) << fallback.explanation;
  const Substitution& f = fallback.substitutions[0];
  EXPECT_EQ(f.candidates[0].object, "carrot");
  EXPECT_FALSE(f.candidates[0].accepted);
  EXPECT_NE(f.candidates[0].verdict.find("breaks the plan"), std::string::npos)
      << f.candidates[0].verdict;
  EXPECT_EQ(f.chosen, "banana");
  EXPECT_TRUE(pddl::ValidatePlan(domain_, fallback.problem, fallback.plan).valid);
}

TEST_F(Salad, InferredAffordancesCountOnlyWhenAllowed) {
  // A model (trained elsewhere, activated in SQL) predicts that a fork stirs.
  auto psql = roar::testing::Psql(
      server_->db_conninfo(),
      "INSERT INTO roar.objects(name) VALUES ('fork');"
      "INSERT INTO roar.models(version, learner) VALUES (3, 'ha');"
      "INSERT INTO roar.predictions VALUES (3, 'fork', 'stir', 'with', 0.9, 0.8);"
      "SELECT roar.activate_model(3);");
  ASSERT_EQ(psql.exit_code, 0) << psql.err;
  auto scene = LoadScene(SaladFile("experiment3.scene.json"));
  ROAR_ASSERT_OK(scene);
  scene->objects.erase(std::remove_if(scene->objects.begin(), scene->objects.end(),
                                      [](const SceneObject& o) { return o.name == "knife"; }),
                       scene->objects.end());
  scene->objects.push_back(SceneObject{.name = "fork", .category = "fork", .pose = {}, .attributes = {}});
  scene->objects.push_back(SceneObject{.name = "cleaver", .category = "cleaver", .pose = {}, .attributes = {}});
  ASSERT_TRUE(roar::testing::WaitFor([&] {
    auto a = client_->GetAffordances("fork");
    return a.ok() && a->affordances_size() == 1;
  }));
  EXPECT_FALSE(Run(*scene).has_plan) << "known-only: nothing stirs";
  SubstitutionOptions with_inferred;
  auto r = PlanWithSubstitution(domain_, affordances_, problem_, *scene, *client_, with_inferred);
  ROAR_ASSERT_OK(r);
  ASSERT_TRUE(r->has_plan) << r->explanation;
  const Substitution* spoon = nullptr;
  for (const auto& s : r->substitutions) {
    if (s.missing == "spoon") spoon = &s;
  }
  ASSERT_NE(spoon, nullptr);
  EXPECT_EQ(spoon->chosen, "fork");
  ASSERT_FALSE(spoon->candidates[0].evidence.empty());
  EXPECT_TRUE(spoon->candidates[0].evidence[0].inferred);
  EXPECT_EQ(spoon->candidates[0].evidence[0].model_version, 3);
}

TEST_F(Salad, AnAffordancePredicateRoarDoesNotDefineIsAClearError) {
  std::vector<std::string> extra = affordances_;
  extra.push_back("PPObj2");
  auto scene = LoadScene(SaladFile("experiment1.scene.json"));
  ROAR_ASSERT_OK(scene);
  auto r = PlanWithSubstitution(domain_, extra, problem_, *scene, *client_);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("PPObj2"), std::string::npos) << r.status();
}

TEST_F(Salad, TheCommandPrintsSubstitutionsAndExitsByOutcome) {
  auto run = [&](const std::string& scene, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {ROAR_ROBOT_BINARY, "plan",
                                     "--domain",        SaladFile("domain.pddl"),
                                     "--problem",       SaladFile("problem.pddl"),
                                     "--scene",         SaladFile(scene),
                                     "--server",        server_->address(),
                                     "--known-only"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return roar::testing::RunCommand(argv);
  };
  auto two = run("experiment2.scene.json");
  EXPECT_EQ(two.exit_code, 0) << two.err;
  for (const char* text :
       {"missing from the scene: cucumber", "substitutes for cucumber", "banana  rank 0.50",
        "chosen: the updated plan is valid", "(cut banana knife board)"}) {
    EXPECT_NE(two.out.find(text), std::string::npos) << text << "\n" << two.out;
  }
  auto json = run("experiment3.scene.json", {"--json"});
  EXPECT_EQ(json.exit_code, 0);
  EXPECT_NE(json.out.find("\"chosen\":\"knife\""), std::string::npos) << json.out;
  auto none = run("experiment4.scene.json");
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.out.find("no scene object holds cutWith"), std::string::npos) << none.out;
  auto down = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "plan", "--domain", SaladFile("domain.pddl"), "--problem",
       SaladFile("problem.pddl"), "--scene", SaladFile("experiment1.scene.json"), "--server",
       "127.0.0.1:1", "--timeout-ms", "300"});
  EXPECT_EQ(down.exit_code, 4) << down.err;
  auto missing = run("nonexistent.scene.json");
  EXPECT_EQ(missing.exit_code, 3);
}

}  // namespace
}  // namespace roar::robot
