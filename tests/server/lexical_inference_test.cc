// Objects ROAR has never observed, served by lexical inference (WordNet),
// through a real server on loopback over the embedded cluster: the salad's
// knowledge and the wider kitchen's without the pumpkin, after a training job.
#include "read/lexical_inference.h"

#include <algorithm>
#include <fstream>

#include "learning_helpers.h"
#include "roar/client/client.h"
#include "roar/learners/lexicon.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::FreshDatabase;
using roar::testing::ImportKnowledge;
using roar::testing::SourcePath;
using roar::testing::WaitFor;

std::string SaladFile(const std::string& file) {
  return SourcePath("robot/scenarios/salad/" + file);
}

// Whether WordNet's files are where the lexicon looks (Debian's wordnet-base).
bool HaveWordNet() { return learners::Lexicon::Open(learners::Lexicon::DefaultDir()).ok(); }

// A server with the given lexicon options over the salad's and the kitchen's
// knowledge (but the kitchen's pumpkin rows, so that the pumpkin is an
// object ROAR has never observed), optionally after training `ha`.
class NeverObserved : public ::testing::Test {
 protected:
  void Start(LexiconMode mode, bool known_only, bool train) {
    ServerOptions options = roar::testing::LearningServerOptions(FreshDatabase(), {"ha"});
    options.lexicon.mode = mode;
    options.known_only = known_only;
    auto s = Server::Start(options);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
    ROAR_ASSERT_OK(ImportKnowledge(*client_, SaladFile("knowledge.csv")));
    const std::filesystem::path kitchen = dir_.path() / "kitchen-without-pumpkin.csv";
    {
      std::ifstream in(SaladFile("kitchen.csv"));
      std::ofstream out(kitchen);
      for (std::string line; std::getline(in, line);) {
        if (line.rfind("pumpkin,", 0) != 0) out << line << "\n";
      }
    }
    ROAR_ASSERT_OK(ImportKnowledge(*client_, kitchen.string()));
    if (!train) return;
    auto job = roar::testing::Train(*client_, "ha");
    ROAR_ASSERT_OK(job);
    ASSERT_EQ(job->state(), v1::JOB_STATE_SUCCEEDED) << job->DebugString();
    ASSERT_GT(job->model_version(), 0);
    version_ = job->model_version();
    job_ = *job;
    // Until the read model serves the model: one of its predictions shows
    // (candidates below 0.5 included: with the lexicon a model may rate none
    // of these objects' unknown cells likelier than not).
    ASSERT_TRUE(WaitFor(
        [&] {
          for (const char* o : {"zucchini", "squash", "carrot", "knife", "bowl", "banana",
                                "cucumber", "spoon", "apple", "plate", "pot", "tray"}) {
            v1::GetAffordancesRequest req;
            req.set_object(o);
            req.set_min_score(0.0);
            auto r = client_->GetAffordances(req);
            if (!r.ok()) continue;
            for (const auto& a : r->affordances()) {
              if (a.provenance() == v1::PROVENANCE_INFERRED && a.model_version() == version_) {
                return true;
              }
            }
          }
          return false;
        },
        std::chrono::seconds(60)))
        << "model " << version_ << " is not served";
  }

  // The GetAffordances affordance of (action, role), or nullptr.
  static const v1::Affordance* Find(const v1::GetAffordancesResponse& r, const std::string& action,
                                    const std::string& role) {
    for (const auto& a : r.affordances()) {
      if (a.action() == action && a.role() == role) return &a;
    }
    return nullptr;
  }

  v1::FindSubstitutesResponse Substitutes(std::vector<std::string> scene,
                                          std::map<std::string, std::string> categories = {}) {
    v1::FindSubstitutesRequest req;
    req.set_missing_object("cucumber");
    for (const char* p : {"cutObj", "dropObj", "PPObj"}) req.add_required_predicates(p);
    for (auto& s : scene) req.add_scene_objects(s);
    for (auto& [o, c] : categories) (*req.mutable_scene_categories())[o] = c;
    auto r = client_->FindSubstitutes(req);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : v1::FindSubstitutesResponse{};
  }

  roar::testing::TempDir dir_;
  std::unique_ptr<Server> server_;
  std::unique_ptr<Client> client_;
  int64_t version_ = 0;
  v1::Job job_;
};

TEST_F(NeverObserved, TrainingJobsTakeTheLexiconWhereValidationSaysItHelps) {
  Start(LexiconMode::kWordNet, /*known_only=*/false, /*train=*/true);
  std::string log;
  for (const auto& line : job_.log()) log += line + "\n";
  EXPECT_NE(log.find("objects found in WordNet"), std::string::npos) << log;
  // Validation tried the learner without the lexicon and with it, and says
  // which it kept and why.
  EXPECT_NE(log.find("lexicon: validation chose lexicon_weight="), std::string::npos) << log;
  EXPECT_NE(log.find("without the lexicon"), std::string::npos) << log;
  const v1::Model model = roar::testing::ModelOf(*client_, version_);
  ASSERT_TRUE(model.parameters().contains("lexicon_weight")) << model.DebugString();
  const std::string weight = model.parameters().at("lexicon_weight");
  EXPECT_NE(log.find("chose lexicon_weight=" + weight), std::string::npos) << log;
}

TEST_F(NeverObserved, WithTheLexiconOffTrainingJobsDoNotUseIt) {
  Start(LexiconMode::kOff, /*known_only=*/false, /*train=*/true);
  for (const auto& line : job_.log()) EXPECT_EQ(line.find("lexicon"), std::string::npos) << line;
}

TEST_F(NeverObserved, ThePumpkinIsInferredCuttableFromItsNearestKnownObjects) {
  ASSERT_TRUE(HaveWordNet()) << "WordNet is not installed (scripts/install-deps installs wordnet-base)";
  Start(LexiconMode::kWordNet, false, true);
  auto r = client_->GetAffordances("pumpkin");
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(r->object(), "pumpkin");
  const v1::Affordance* cut = Find(*r, "cut", "null");
  ASSERT_NE(cut, nullptr) << r->DebugString();
  EXPECT_EQ(cut->predicate(), "cutObj");
  EXPECT_EQ(cut->provenance(), v1::PROVENANCE_INFERRED);
  EXPECT_EQ(cut->model_version(), 0) << "not a model's prediction";
  EXPECT_EQ(cut->lexical_sense(), "pumpkin.n.02");
  EXPECT_GE(cut->score(), 0.5);
  EXPECT_GT(cut->confidence(), 0);
  ASSERT_FALSE(cut->inferred_from().empty());
  // Its neighbours are the vegetables the kitchen knows, the squash first
  // (the pumpkin's sibling, whose plant bears it), the cucumber among them.
  const auto& from = cut->inferred_from();
  EXPECT_EQ(from[0], "squash") << cut->DebugString();
  EXPECT_NE(std::find(from.begin(), from.end(), "cucumber"), from.end()) << cut->DebugString();
  EXPECT_TRUE(std::find(from.begin(), from.end(), "knife") == from.end()) << cut->DebugString();
  for (const auto& a : r->affordances()) {
    EXPECT_EQ(a.provenance(), v1::PROVENANCE_INFERRED) << a.DebugString();
    EXPECT_EQ(a.lexical_sense(), "pumpkin.n.02");
  }
  // ScoreRelations says the same about the cell.
  v1::ScoreRelationsRequest req;
  auto* cell = req.add_cells();
  cell->set_object("pumpkin");
  cell->set_action("cut");
  cell->set_role("null");
  auto scored = client_->ScoreRelations(req);
  ROAR_ASSERT_OK(scored);
  ASSERT_EQ(scored->scores_size(), 1);
  const v1::CellScore& s = scored->scores(0);
  EXPECT_EQ(s.provenance(), v1::PROVENANCE_INFERRED);
  EXPECT_DOUBLE_EQ(s.score(), cut->score());
  EXPECT_DOUBLE_EQ(s.confidence(), cut->confidence());
  EXPECT_EQ(s.lexical_sense(), "pumpkin.n.02");
  EXPECT_EQ(std::vector<std::string>(s.inferred_from().begin(), s.inferred_from().end()),
            std::vector<std::string>(from.begin(), from.end()));
  // Without inferred affordances, the pumpkin is unknown as before.
  auto known = client_->GetAffordances("pumpkin", /*known_only=*/true);
  EXPECT_EQ(known.status().code(), absl::StatusCode::kNotFound) << known.status();
}

TEST_F(NeverObserved, APumpkinReplacesTheCucumberAfterEveryObjectThatHoldsItsFacts) {
  ASSERT_TRUE(HaveWordNet()) << "WordNet is not installed (scripts/install-deps installs wordnet-base)";
  Start(LexiconMode::kWordNet, false, true);
  auto r =
      Substitutes({"hand", "pumpkin", "banana", "knife", "brick", "carrot", "bowl", "zucchini"},
                  {{"pumpkin", "cucumber"}, {"brick", "brick"}});
  std::vector<std::string> order;
  for (const auto& m : r.substitutes()) order.push_back(m.object());
  ASSERT_NE(std::find(order.begin(), order.end(), "pumpkin"), order.end()) << r.DebugString();
  // Every object that holds the three as facts comes before it.
  const auto pumpkin = std::find(order.begin(), order.end(), "pumpkin") - order.begin();
  for (const char* fact_holder : {"banana", "carrot", "zucchini"}) {
    auto at = std::find(order.begin(), order.end(), fact_holder) - order.begin();
    EXPECT_LT(at, pumpkin) << fact_holder << " holds the affordances as facts: " << r.DebugString();
  }
  const v1::ObjectMatch& m = r.substitutes(static_cast<int>(pumpkin));
  for (const auto& e : m.evidence()) {
    EXPECT_EQ(e.provenance(), v1::PROVENANCE_INFERRED);
    EXPECT_EQ(e.lexical_sense(), "pumpkin.n.02");
    EXPECT_FALSE(e.inferred_from().empty());
    EXPECT_GE(e.score(), 0.5);
  }
  // The brick is nothing like a cucumber: its nearest known objects (none of
  // them food) hold none of the three, so it is rejected, not offered.
  EXPECT_EQ(std::find(order.begin(), order.end(), "brick"), order.end()) << r.DebugString();
  bool brick_rejected = false;
  for (const auto& rej : r.rejected()) brick_rejected |= rej.object() == "brick";
  EXPECT_TRUE(brick_rejected) << r.DebugString();
  EXPECT_EQ(std::find(order.begin(), order.end(), "knife"), order.end()) << r.DebugString();
}

// A missing object ROAR has never observed: its required predicates are
// those the lexicon infers from its nearest known objects, named in the
// answer; a word the lexicon does not know is NOT_FOUND unless given a
// category it knows.
TEST_F(NeverObserved, AMissingPumpkinIsReplacedByWhatHoldsItsInferredPredicates) {
  ASSERT_TRUE(HaveWordNet()) << "WordNet is not installed (scripts/install-deps installs wordnet-base)";
  Start(LexiconMode::kWordNet, false, true);
  v1::FindSubstitutesRequest req;
  req.set_missing_object("pumpkin");
  for (const char* o : {"hand", "cucumber", "banana", "knife", "bowl"}) req.add_scene_objects(o);
  auto r = client_->FindSubstitutes(req);
  ROAR_ASSERT_OK(r);
  const auto& required = r->required_predicates();
  EXPECT_NE(std::find(required.begin(), required.end(), "cutObj"), required.end())
      << r->DebugString();
  ASSERT_FALSE(r->required_inferred_from().empty()) << r->DebugString();
  EXPECT_EQ(r->required_inferred_from(0), "squash") << r->DebugString();
  std::vector<std::string> offered;
  for (const auto& m : r->substitutes()) offered.push_back(m.object());
  EXPECT_NE(std::find(offered.begin(), offered.end(), "cucumber"), offered.end())
      << r->DebugString();
  EXPECT_EQ(std::find(offered.begin(), offered.end(), "knife"), offered.end()) << r->DebugString();
  // A missing object the lexicon does not know, with and without a category.
  req.set_missing_object("qwzx");
  auto unknown = client_->FindSubstitutes(req);
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound) << unknown.status();
  EXPECT_NE(unknown.status().message().find("name the required predicates"), std::string::npos)
      << unknown.status();
  req.set_missing_category("cucumber");
  auto by_category = client_->FindSubstitutes(req);
  ROAR_ASSERT_OK(by_category);
  EXPECT_FALSE(by_category->required_predicates().empty()) << by_category->DebugString();
  // A known missing object's predicates are its facts, with nothing inferred.
  req.set_missing_object("cucumber");
  auto known = client_->FindSubstitutes(req);
  ROAR_ASSERT_OK(known);
  EXPECT_TRUE(known->required_inferred_from().empty()) << known->DebugString();
}

// A lexical inference never outranks evidence: its confidence stays below
// one observation's (0.5), and once the object is observed its facts are
// served instead, more confident than what was inferred.
TEST_F(NeverObserved, AnInferenceIsNeverAsSureAsOneObservation) {
  ASSERT_TRUE(HaveWordNet()) << "WordNet is not installed (scripts/install-deps installs wordnet-base)";
  Start(LexiconMode::kWordNet, false, true);
  double inferred = 0;
  int cells = 0;
  for (const char* word : {"pumpkin", "courgette", "cantaloupe", "saucer", "cleaver", "brick",
                           "grapefruit", "skillet"}) {
    v1::GetAffordancesRequest req;
    req.set_object(word);
    req.set_min_score(0);
    auto r = client_->GetAffordances(req);
    if (!r.ok()) {
      EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound) << word << ": " << r.status();
      continue;
    }
    for (const auto& a : r->affordances()) {
      if (a.lexical_sense().empty()) continue;  // a known object's own cell
      ++cells;
      EXPECT_LT(a.confidence(), 0.5) << word << ": " << a.DebugString();
      EXPECT_LE(a.confidence(), std::abs(2 * a.score() - 1) * kLexicalBoundCap);
      if (std::string(word) == "pumpkin" && a.action() == "cut") inferred = a.confidence();
    }
  }
  EXPECT_GT(cells, 10);
  ASSERT_GT(inferred, 0);
  // One observation of the pumpkin: its fact is served, at 0.5.
  ROAR_ASSERT_OK(client_->Observe(roar::testing::OneObservation("pumpkin", "cut", "null")));
  ASSERT_TRUE(WaitFor([&] {
    auto r = client_->GetAffordances("pumpkin");
    const v1::Affordance* a = r.ok() ? Find(*r, "cut", "null") : nullptr;
    return a != nullptr && a->provenance() == v1::PROVENANCE_KNOWN;
  }));
  auto r = client_->GetAffordances("pumpkin");
  ROAR_ASSERT_OK(r);
  const v1::Affordance* fact = Find(*r, "cut", "null");
  ASSERT_NE(fact, nullptr);
  EXPECT_GT(fact->confidence(), inferred);
  EXPECT_TRUE(fact->lexical_sense().empty());
}

TEST_F(NeverObserved, KnownOnlyAndLexiconOffKeepNotFound) {
  for (const bool known_only : {true, false}) {
    SCOPED_TRACE(known_only ? "--known-only" : "--lexicon off");
    Start(known_only ? LexiconMode::kAuto : LexiconMode::kOff, known_only, false);
    auto r = client_->GetAffordances("pumpkin");
    EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound) << r.status();
    EXPECT_NE(r.status().message().find("not known to ROAR"), std::string::npos) << r.status();
    v1::FindSubstitutesRequest missing;
    missing.set_missing_object("pumpkin");
    missing.add_scene_objects("banana");
    EXPECT_EQ(client_->FindSubstitutes(missing).status().code(), absl::StatusCode::kNotFound);
    auto subs = Substitutes({"pumpkin", "banana"}, {{"pumpkin", "cucumber"}});
    ASSERT_EQ(subs.unknown_scene_objects_size(), 1);
    EXPECT_EQ(subs.unknown_scene_objects(0), "pumpkin");
    ASSERT_EQ(subs.substitutes_size(), 1);
    EXPECT_EQ(subs.substitutes(0).object(), "banana");
    server_.reset();
  }
}

TEST_F(NeverObserved, AWordTheLexiconDoesNotKnowIsNotFound) {
  ASSERT_TRUE(HaveWordNet()) << "WordNet is not installed (scripts/install-deps installs wordnet-base)";
  Start(LexiconMode::kWordNet, false, false);
  auto r = client_->GetAffordances("qwzx");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound) << r.status();
  EXPECT_NE(r.status().message().find("lexicon"), std::string::npos) << r.status();
  EXPECT_NE(r.status().message().find("qwzx"), std::string::npos) << r.status();
  // With a category the lexicon knows, the word is the category's.
  v1::GetAffordancesRequest req;
  req.set_object("qwzx");
  req.set_category("cucumber");
  auto by_category = client_->GetAffordances(req);
  ROAR_ASSERT_OK(by_category);
  const v1::Affordance* cut = Find(*by_category, "cut", "null");
  ASSERT_NE(cut, nullptr) << by_category->DebugString();
  EXPECT_EQ(cut->provenance(), v1::PROVENANCE_INFERRED);
  EXPECT_EQ(cut->lexical_sense().rfind("cucumber.n.", 0), 0u) << cut->lexical_sense();
  // In a scene it is unknown (not an error), and scoring its cells says unknown.
  auto subs = Substitutes({"qwzx", "banana"});
  ASSERT_EQ(subs.unknown_scene_objects_size(), 1);
  EXPECT_EQ(subs.unknown_scene_objects(0), "qwzx");
  v1::ScoreRelationsRequest score;
  auto* cell = score.add_cells();
  cell->set_object("qwzx");
  cell->set_action("cut");
  cell->set_role("null");
  auto scored = client_->ScoreRelations(score);
  ROAR_ASSERT_OK(scored);
  EXPECT_EQ(scored->scores(0).provenance(), v1::PROVENANCE_UNKNOWN);
}

// The known objects' senses and the neighbours found are kept from one
// snapshot to the next, but a new known object is a neighbour from the
// snapshot that shows it on.
TEST_F(NeverObserved, ANewKnownObjectBecomesANeighbour) {
  ASSERT_TRUE(HaveWordNet()) << "WordNet is not installed (scripts/install-deps installs wordnet-base)";
  ServerOptions options = roar::testing::ServerOptionsFor(FreshDatabase());
  options.lexicon.mode = LexiconMode::kWordNet;
  auto s = Server::Start(options);
  ASSERT_TRUE(s.ok()) << s.status();
  Client client(ClientOptions{.address = (*s)->address()});
  ROAR_ASSERT_OK(ImportKnowledge(client, SaladFile("knowledge.csv")));
  auto first_neighbour = [&](const std::string& object) -> std::string {
    auto r = client.GetAffordances(object);
    if (!r.ok() || r->affordances().empty()) return r.status().ToString();
    const v1::Affordance* cut = Find(*r, "cut", "null");
    return cut != nullptr && !cut->inferred_from().empty() ? cut->inferred_from(0) : "";
  };
  // "courgette" is WordNet's other name of the zucchini; nothing the salad
  // knows is that near to it (the cucumber, at 0.78, is not).
  const std::string before = first_neighbour("courgette");
  EXPECT_NE(before.find("no object it knows is like"), std::string::npos) << before;
  v1::ObserveRequest req;
  for (const char* action : {"cut", "drop"}) {
    auto* o = req.add_observations();
    o->set_object("zucchini");
    o->set_action(action);
    o->set_role("null");
    o->set_score(1);
    o->set_source(v1::SOURCE_IMPORT);
  }
  ROAR_ASSERT_OK(client.Observe(req));
  ASSERT_TRUE(WaitFor([&] { return client.GetAffordances("zucchini").ok(); }));
  EXPECT_EQ(first_neighbour("courgette"), "zucchini");
}

TEST_F(NeverObserved, AutoWithoutWordNetStartsWithTheLexiconOff) {
  ServerOptions options = roar::testing::ServerOptionsFor(FreshDatabase());
  options.lexicon.mode = LexiconMode::kAuto;
  options.lexicon.dir = (dir_.path() / "no-wordnet").string();
  auto s = Server::Start(options);
  ASSERT_TRUE(s.ok()) << s.status();
  Client client(ClientOptions{.address = (*s)->address()});
  ROAR_ASSERT_OK(ImportKnowledge(client, SaladFile("knowledge.csv")));
  EXPECT_EQ(client.GetAffordances("pumpkin").status().code(), absl::StatusCode::kNotFound);
  s->reset();
  options.lexicon.mode = LexiconMode::kWordNet;
  options.db = FreshDatabase();
  auto refused = Server::Start(options);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("--lexicon wordnet"), std::string::npos)
      << refused.status();
  EXPECT_NE(refused.status().message().find("wordnet-base"), std::string::npos) << refused.status();
}

}  // namespace
}  // namespace roar::server
