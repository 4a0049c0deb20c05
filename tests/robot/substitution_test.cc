// Object substitution (Alg. 1) against a real server loaded with the salad
// scenario's knowledge: the paper's experiments and what it leaves out.
#include "roar/robot/substitution.h"

#include <set>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "roar/client/client.h"
#include "roar/planner/parser.h"
#include "roar/planner/problem_edit.h"
#include "roar/planner/validator.h"
#include "roar_testing.h"

namespace roar::robot {
namespace {
using roar::testing::SourcePath;

std::string SaladFile(const std::string& file) {
  return SourcePath("robot/scenarios/salad/" + file);
}

std::set<std::string> Steps(const std::vector<planner::PlanStep>& plan) {
  std::set<std::string> out;
  for (const auto& s : plan) out.insert(s.ToString());
  return out;
}

// The salad scenario's domain, prototypical problem and declared affordances.
void LoadSaladPlanning(planner::Domain* domain, planner::Problem* problem,
                       std::vector<std::string>* affordances) {
  auto d = planner::LoadDomain(SaladFile("domain.pddl"));
  ROAR_ASSERT_OK(d);
  *domain = std::move(*d);
  auto p = planner::LoadProblem(SaladFile("problem.pddl"), *domain);
  ROAR_ASSERT_OK(p);
  *problem = std::move(*p);
  auto a = DeclaredAffordances(SaladFile("domain.pddl"), *domain);
  ROAR_ASSERT_OK(a);
  *affordances = std::move(*a);
}

class Salad : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {}
  void SetUp() override {
    server_ = roar::testing::StartServer();
    ASSERT_NE(server_, nullptr);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
    ROAR_ASSERT_OK(roar::testing::ImportKnowledge(*client_, SaladFile("knowledge.csv")));
    LoadSaladPlanning(&domain_, &problem_, &affordances_);
  }

  SubstitutionResult Run(const std::string& scene_file, const planner::Problem* problem = nullptr) {
    auto scene = exec::LoadScene(SaladFile(scene_file));
    EXPECT_TRUE(scene.ok()) << scene.status();
    return Run(*scene, problem);
  }
  SubstitutionResult Run(const exec::Scene& scene, const planner::Problem* problem = nullptr) {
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
  planner::Domain domain_;
  planner::Problem problem_;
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
  EXPECT_TRUE(planner::ValidatePlan(domain_, r.problem, r.plan).valid);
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
  EXPECT_TRUE(planner::ValidatePlan(domain_, r.problem, r.plan).valid);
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
  EXPECT_TRUE(planner::ValidatePlan(domain_, r.problem, r.plan).valid);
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
  auto scene = exec::LoadScene(SaladFile("experiment4.scene.json"));
  ROAR_ASSERT_OK(scene);
  scene->objects.push_back(
      exec::SceneObject{.name = "scissors", .category = "scissors", .pose = {}, .attributes = {}});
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
  planner::Problem odd = problem_;
  ROAR_ASSERT_OK(planner::AddObject(domain_, &odd, "carrot", "hand"));
  SubstitutionResult fallback = Run("two-candidates.scene.json", &odd);
  ASSERT_TRUE(fallback.has_plan) << fallback.explanation;
  const Substitution& f = fallback.substitutions[0];
  EXPECT_EQ(f.candidates[0].object, "carrot");
  EXPECT_FALSE(f.candidates[0].accepted);
  EXPECT_NE(f.candidates[0].verdict.find("breaks the plan"), std::string::npos)
      << f.candidates[0].verdict;
  EXPECT_EQ(f.chosen, "banana");
  EXPECT_TRUE(planner::ValidatePlan(domain_, fallback.problem, fallback.plan).valid);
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
  auto scene = exec::LoadScene(SaladFile("experiment3.scene.json"));
  ROAR_ASSERT_OK(scene);
  scene->objects.erase(std::remove_if(scene->objects.begin(), scene->objects.end(),
                                      [](const exec::SceneObject& o) { return o.name == "knife"; }),
                       scene->objects.end());
  scene->objects.push_back(
      exec::SceneObject{.name = "fork", .category = "fork", .pose = {}, .attributes = {}});
  scene->objects.push_back(
      exec::SceneObject{.name = "cleaver", .category = "cleaver", .pose = {}, .attributes = {}});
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
  auto scene = exec::LoadScene(SaladFile("experiment1.scene.json"));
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

// ------------------------------------------------ objects ROAR has never observed

// A server with the lexicon on (WordNet) over the salad's knowledge: a scene
// object ROAR has never observed is inferred from the known objects nearest
// to it in WordNet.
class SaladWithLexicon : public Salad {
 protected:
  void SetUp() override {
    server::ServerOptions options = roar::testing::ServerOptionsFor(roar::testing::FreshDatabase());
    options.lexicon.mode = server::LexiconMode::kWordNet;
    auto started = server::Server::Start(std::move(options));
    // Without WordNet (scripts/install-deps installs wordnet-base) the start fails, naming it.
    ROAR_ASSERT_OK(started);
    server_ = std::move(*started);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
    ROAR_ASSERT_OK(roar::testing::ImportKnowledge(*client_, SaladFile("knowledge.csv")));
    LoadSaladPlanning(&domain_, &problem_, &affordances_);
  }
  SubstitutionResult RunWithInferred(const std::string& scene_file) {
    auto scene = exec::LoadScene(SaladFile(scene_file));
    EXPECT_TRUE(scene.ok()) << scene.status();
    SubstitutionOptions options;  // inferred affordances count
    auto r = PlanWithSubstitution(domain_, affordances_, problem_, *scene, *client_, options);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : SubstitutionResult{};
  }
};

TEST_F(SaladWithLexicon, ThePumpkinReplacesTheCucumberByLexicalInference) {
  SubstitutionResult r = RunWithInferred("pumpkin.scene.json");
  ASSERT_TRUE(r.has_plan) << r.explanation;
  EXPECT_EQ(std::find(r.unknown_scene_objects.begin(), r.unknown_scene_objects.end(), "pumpkin"),
            r.unknown_scene_objects.end());
  ASSERT_EQ(r.substitutions.size(), 1u);
  const Substitution& s = r.substitutions[0];
  EXPECT_EQ(s.missing, "cucumber");
  EXPECT_EQ(s.chosen, "pumpkin");
  ASSERT_FALSE(s.candidates.empty());
  EXPECT_EQ(s.candidates[0].object, "pumpkin");
  ASSERT_EQ(s.candidates[0].evidence.size(), 3u);
  for (const AffordanceEvidence& e : s.candidates[0].evidence) {
    EXPECT_TRUE(e.inferred) << e.predicate;
    EXPECT_EQ(e.model_version, 0) << e.predicate;
    EXPECT_EQ(e.lexical_sense, "pumpkin.n.02") << e.predicate;
    ASSERT_FALSE(e.inferred_from.empty()) << e.predicate;
    EXPECT_EQ(e.inferred_from[0], "cucumber") << e.predicate;
    EXPECT_GE(e.score, 0.5) << e.predicate;
    EXPECT_LT(e.confidence, 0.5) << e.predicate;
  }
  EXPECT_EQ(Steps(r.plan),
            (std::set<std::string>{"(pick_place pumpkin hand table board)",
                                   "(cut pumpkin knife board)", "(pour dressing hand bottle bowl)",
                                   "(drop pumpkin hand board bowl)", "(stir bowl spoon)"}));
  EXPECT_TRUE(planner::ValidatePlan(domain_, r.problem, r.plan).valid);
  // Known-only, the pumpkin is unknown again and there is no plan.
  SubstitutionResult known = Run("pumpkin.scene.json");
  EXPECT_FALSE(known.has_plan);
}

TEST_F(SaladWithLexicon, ABrickInTheCucumbersPlaceIsRefused) {
  SubstitutionResult r = RunWithInferred("brick.scene.json");
  EXPECT_FALSE(r.has_plan);
  ASSERT_EQ(r.substitutions.size(), 1u) << r.explanation;
  EXPECT_EQ(r.substitutions[0].missing, "cucumber");
  EXPECT_TRUE(r.substitutions[0].chosen.empty());
  for (const Candidate& c : r.substitutions[0].candidates) EXPECT_NE(c.object, "brick");
  EXPECT_NE(r.explanation.find("cucumber is missing"), std::string::npos) << r.explanation;
}

TEST_F(SaladWithLexicon, TheCommandSaysWhatThePumpkinWasInferredFrom) {
  auto run = [&](const std::string& scene) {
    return roar::testing::RunCommand(
        {ROAR_ROBOT_BINARY, "plan", "--domain", SaladFile("domain.pddl"), "--problem",
         SaladFile("problem.pddl"), "--scene", SaladFile(scene), "--server", server_->address()});
  };
  auto pumpkin = run("pumpkin.scene.json");
  EXPECT_EQ(pumpkin.exit_code, 0) << pumpkin.err << pumpkin.out;
  for (const char* text : {"substitutes for cucumber", "pumpkin  rank ", "cutObj 1.00/",
                           "inferred from cucumber", "(lexicon: pumpkin.n.02)",
                           "chosen: the updated plan is valid", "(cut pumpkin knife board)"}) {
    EXPECT_NE(pumpkin.out.find(text), std::string::npos) << text << "\n" << pumpkin.out;
  }
  EXPECT_EQ(pumpkin.out.find("knows no affordance of: hand, pumpkin"), std::string::npos)
      << pumpkin.out;
  auto brick = run("brick.scene.json");
  EXPECT_EQ(brick.exit_code, 1) << brick.err << brick.out;
  EXPECT_NE(brick.out.find("cucumber is missing"), std::string::npos) << brick.out;
}

// ------------------------------------------------ after a real training job

// How the knowledge was learnt from: which learners trained (one job each, in
// order), whether the wider kitchen's knowledge was imported too (enough
// evidence for a model to be judged; the salad's own 22 cells are not), and
// whether the executions of experiments 1-3 were recorded as roar-robot run
// records them.
struct Learnt {
  std::vector<std::string> learners;
  bool kitchen = false;
  bool executions = false;
};

// Readable test parameters in CTest's output.
void PrintTo(const Learnt& l, std::ostream* os) {
  for (const auto& name : l.learners) *os << name << " ";
  *os << (l.kitchen ? "kitchen" : "salad only") << (l.executions ? " + executions" : "");
}

std::string LearntName(const ::testing::TestParamInfo<Learnt>& info) {
  std::string name;
  for (const auto& l : info.param.learners) name += l + "_";
  name += info.param.kitchen ? "Kitchen" : "SaladOnly";
  if (info.param.executions) name += "WithExecutions";
  return name;
}

class SaladAfterTraining : public ::testing::TestWithParam<Learnt> {
 protected:
  void SetUp() override {
    server::ServerOptions options = roar::testing::ServerOptionsFor(roar::testing::FreshDatabase());
    options.learning.learners = GetParam().learners;
    options.learning.retrain_after_observations = 0;
    options.learning.retrain_after = std::chrono::seconds(0);
    auto started = server::Server::Start(std::move(options));
    ROAR_ASSERT_OK(started);
    server_ = std::move(*started);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
    ROAR_ASSERT_OK(roar::testing::ImportKnowledge(*client_, SaladFile("knowledge.csv")));
    if (GetParam().kitchen) {
      ROAR_ASSERT_OK(roar::testing::ImportKnowledge(*client_, SaladFile("kitchen.csv")));
    }
    if (GetParam().executions) RecordExecutions();
    LoadSaladPlanning(&domain_, &problem_, &affordances_);
  }

  // The affordances the executed steps of experiments 1-3 relied on, each a
  // success (score 1, source execution), once per experiment.
  void RecordExecutions() {
    v1::ObserveRequest req;
    auto add = [&](const std::string& o, const std::string& a, const std::string& r) {
      auto* ob = req.add_observations();
      ob->set_object(o);
      ob->set_action(a);
      ob->set_role(r);
      ob->set_score(1);
      ob->set_source(v1::SOURCE_EXECUTION);
    };
    for (const char* food : {"cucumber", "banana", "cucumber"}) {
      add(food, "pick place", "null");
      add("table", "pick place", "from");
      add("board", "pick place", "to");
      add(food, "cut", "null");
      add("knife", "cut", "with");
      add("board", "cut", "on");
      add("dressing", "pour", "null");
      add("bottle", "pour", "from");
      add("bowl", "pour", "to");
      add(food, "drop", "null");
      add("board", "drop", "from");
      add("bowl", "drop", "to");
      add("bowl", "stir", "null");
    }
    add("spoon", "stir", "with");
    add("spoon", "stir", "with");
    add("knife", "stir", "with");
    ROAR_ASSERT_OK(client_->Observe(req));
  }

  // One real training job; waits for its end.
  v1::Job Train(const std::string& learner) {
    v1::StartTrainingRequest req;
    req.set_learner(learner);
    auto started = client_->StartTraining(req);
    EXPECT_TRUE(started.ok()) << started.status();
    if (!started.ok()) return {};
    absl::StatusOr<v1::Job> job;
    EXPECT_TRUE(roar::testing::WaitFor(
        [&] {
          job = client_->GetJob(started->job_id());
          return job.ok() && (job->state() == v1::JOB_STATE_SUCCEEDED ||
                              job->state() == v1::JOB_STATE_FAILED ||
                              job->state() == v1::JOB_STATE_SKIPPED ||
                              job->state() == v1::JOB_STATE_CANCELLED);
        },
        std::chrono::seconds(300)));
    return job.ok() ? *job : v1::Job();
  }

  // Waits until the read model serves model `version` (one of its predictions).
  void WaitForServed(int64_t version) {
    if (version == 0) return;
    auto q = roar::testing::Psql(
        server_->db_conninfo(),
        absl::StrCat("SELECT object FROM roar.predictions WHERE model_version = ", version,
                     " ORDER BY object LIMIT 1"));
    ASSERT_EQ(q.exit_code, 0) << q.err;
    const std::string object(absl::StripAsciiWhitespace(q.out));
    if (object.empty()) return;  // a model that predicts nothing serves nothing new
    EXPECT_TRUE(roar::testing::WaitFor([&] {
      auto r = client_->GetAffordances(object);
      if (!r.ok()) return false;
      for (const auto& a : r->affordances()) {
        if (a.model_version() == version) return true;
      }
      return false;
    })) << "model " << version << " is not served";
  }

  SubstitutionResult Run(const std::string& scene_file) {
    auto scene = exec::LoadScene(SaladFile(scene_file));
    EXPECT_TRUE(scene.ok()) << scene.status();
    SubstitutionOptions options;  // inferred affordances count
    auto r = PlanWithSubstitution(domain_, affordances_, problem_, *scene, *client_, options);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : SubstitutionResult{};
  }

  // The paper's answers, and no table, hand or bowl as a cutting or stirring tool.
  void ExpectThePapersAnswers() {
    SubstitutionResult one = Run("experiment1.scene.json");
    ASSERT_TRUE(one.has_plan) << one.explanation;
    EXPECT_EQ(Steps(one.plan),
              (std::set<std::string>{"(pick_place cucumber hand table board)",
                                     "(cut cucumber knife board)",
                                     "(pour dressing hand bottle bowl)",
                                     "(drop cucumber hand board bowl)", "(stir bowl spoon)"}));
    SubstitutionResult two = Run("experiment2.scene.json");
    ASSERT_TRUE(two.has_plan) << two.explanation;
    ASSERT_EQ(two.substitutions.size(), 1u);
    EXPECT_EQ(two.substitutions[0].chosen, "banana");
    EXPECT_EQ(Steps(two.plan).count("(cut banana knife board)"), 1u);
    SubstitutionResult three = Run("experiment3.scene.json");
    ASSERT_TRUE(three.has_plan) << three.explanation;
    ASSERT_EQ(three.substitutions.size(), 1u);
    EXPECT_EQ(three.substitutions[0].chosen, "knife");
    EXPECT_EQ(Steps(three.plan).count("(stir bowl knife)"), 1u);
    SubstitutionResult four = Run("experiment4.scene.json");
    EXPECT_FALSE(four.has_plan) << "no knife: no plan";
    EXPECT_NE(four.explanation.find("no scene object holds cutWith"), std::string::npos)
        << four.explanation;
    // Whatever ROAR offers to cut or stir with, never the table, the hand or the bowl.
    for (const char* tool : {"cutWith", "stirWith"}) {
      v1::FindSubstitutesRequest req;
      req.set_missing_object("tool");
      req.add_required_predicates(tool);
      for (const char* o : {"hand", "table", "board", "bowl", "bottle", "dressing", "cucumber",
                            "banana", "carrot", "plate", "pot", "cup"}) {
        req.add_scene_objects(o);
      }
      auto found = client_->FindSubstitutes(req);
      ROAR_ASSERT_OK(found);
      EXPECT_EQ(found->substitutes_size(), 0) << tool << ": " << found->DebugString();
    }
  }

  std::unique_ptr<server::Server> server_;
  std::unique_ptr<Client> client_;
  planner::Domain domain_;
  planner::Problem problem_;
  std::vector<std::string> affordances_;
};

TEST_P(SaladAfterTraining, TheExperimentsKeepThePapersAnswers) {
  int64_t served = 0;
  for (const std::string& learner : GetParam().learners) {
    v1::Job job = Train(learner);
    if (!GetParam().kitchen) {
      // The salad's own knowledge is too little evidence to judge a model.
      EXPECT_EQ(job.state(), v1::JOB_STATE_SKIPPED) << job.DebugString();
      EXPECT_NE(job.error().find("not enough evidence"), std::string::npos) << job.error();
      EXPECT_EQ(job.model_version(), 0);
    } else {
      EXPECT_EQ(job.state(), v1::JOB_STATE_SUCCEEDED) << job.DebugString();
      auto models = client_->ListModels();
      ROAR_ASSERT_OK(models);
      for (const auto& m : models->models()) {
        if (m.active()) served = m.version();
      }
    }
    WaitForServed(served);
    ExpectThePapersAnswers();
  }
  if (GetParam().kitchen) {
    EXPECT_GT(served, 0) << "the kitchen's knowledge promotes a model";
  }
}

INSTANTIATE_TEST_SUITE_P(
    Learners, SaladAfterTraining,
    ::testing::Values(Learnt{{"ha"}, false, false}, Learnt{{"mmr"}, false, true},
                      Learnt{{"ha", "mmr"}, false, false}, Learnt{{"ha"}, true, false},
                      Learnt{{"ha"}, true, true}, Learnt{{"mmr"}, true, false},
                      Learnt{{"mmr"}, true, true}, Learnt{{"ha", "mmr"}, true, true}),
    LearntName);

// Bootstrapping where it should: the apple is known to be cut and picked,
// never dropped; like every other fruit it is inferred droppable and offered
// for the missing cucumber, after the banana, which holds all three as facts.
class AppleBootstrap : public SaladAfterTraining {};

TEST_P(AppleBootstrap, TheAppleIsOfferedThroughItsInferredAffordanceAfterTheBanana) {
  v1::Job job = Train(GetParam().learners[0]);
  ASSERT_EQ(job.state(), v1::JOB_STATE_SUCCEEDED) << job.DebugString();
  ASSERT_GT(job.model_version(), 0);
  WaitForServed(job.model_version());
  auto scene = exec::LoadScene(SaladFile("experiment2.scene.json"));
  ROAR_ASSERT_OK(scene);
  scene->objects.push_back(
      exec::SceneObject{.name = "apple", .category = "apple", .pose = {}, .attributes = {}});
  SubstitutionOptions options;
  auto r = PlanWithSubstitution(domain_, affordances_, problem_, *scene, *client_, options);
  ROAR_ASSERT_OK(r);
  ASSERT_TRUE(r->has_plan) << r->explanation;
  ASSERT_EQ(r->substitutions.size(), 1u);
  const Substitution& s = r->substitutions[0];
  EXPECT_EQ(s.chosen, "banana") << "facts before inferences";
  ASSERT_GE(s.candidates.size(), 2u);
  EXPECT_EQ(s.candidates[0].object, "banana");
  EXPECT_EQ(s.candidates[1].object, "apple");
  bool inferred_drop = false;
  for (const auto& e : s.candidates[1].evidence) {
    if (e.predicate == "dropObj") {
      inferred_drop = e.inferred && e.model_version == job.model_version() && e.score >= 0.5;
    } else {
      EXPECT_FALSE(e.inferred) << e.predicate << " is a fact of the apple";
    }
  }
  EXPECT_TRUE(inferred_drop) << "the apple's dropObj is inferred by model " << job.model_version();
  // Without the banana the apple is chosen, and the command shows the inference.
  scene->objects.erase(
      std::remove_if(scene->objects.begin(), scene->objects.end(),
                     [](const exec::SceneObject& o) { return o.name == "banana"; }),
      scene->objects.end());
  auto apple = PlanWithSubstitution(domain_, affordances_, problem_, *scene, *client_, options);
  ROAR_ASSERT_OK(apple);
  ASSERT_TRUE(apple->has_plan) << apple->explanation;
  EXPECT_EQ(apple->substitutions[0].chosen, "apple");
  EXPECT_EQ(Steps(apple->plan).count("(drop apple hand board bowl)"), 1u);
}

INSTANTIATE_TEST_SUITE_P(Learners, AppleBootstrap,
                         ::testing::Values(Learnt{{"ha"}, true, false}, Learnt{{"mmr"}, true, false}),
                         LearntName);

}  // namespace
}  // namespace roar::robot
