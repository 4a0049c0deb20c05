// AffordanceService through a real server on loopback over the embedded
// cluster, loaded with the paper's Table II.
#include <pqxx/pqxx>

#include "roar/client/client.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::FreshDatabase;
using roar::testing::ImportKnowledge;
using roar::testing::Psql;
using roar::testing::SourcePath;
using roar::testing::WaitFor;

class Table2 : public ::testing::Test {
 protected:
  void SetUp() override {
    auto options = roar::testing::ServerOptionsFor(db_);
    options.max_batch = 50;
    options.change_log_capacity = 8;
    auto s = Server::Start(options);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
    ROAR_ASSERT_OK(ImportKnowledge(*client_, SourcePath("robot/scenarios/salad/roar-table2.csv")));
  }

  std::set<std::string> Predicates(const std::string& object, bool known_only = false) {
    std::set<std::string> out;
    auto r = client_->GetAffordances(object, known_only);
    EXPECT_TRUE(r.ok()) << r.status();
    if (r.ok()) {
      for (const auto& a : r->affordances()) out.insert(a.predicate());
    }
    return out;
  }

  v1::FindSubstitutesResponse Substitutes(const std::string& missing,
                                          std::vector<std::string> scene) {
    v1::FindSubstitutesRequest req;
    req.set_missing_object(missing);
    for (auto& s : scene) req.add_scene_objects(s);
    auto r = client_->FindSubstitutes(req);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : v1::FindSubstitutesResponse{};
  }

  void Observe(const std::string& object, const std::string& action, const std::string& role,
               double score, double weight, v1::Source source) {
    v1::ObserveRequest req;
    auto* o = req.add_observations();
    o->set_object(object);
    o->set_action(action);
    o->set_role(role);
    o->set_score(score);
    o->set_weight(weight);
    o->set_source(source);
    ROAR_ASSERT_OK(client_->Observe(req));
  }

  std::string db_ = FreshDatabase();
  std::unique_ptr<Server> server_;
  std::unique_ptr<Client> client_;
};

std::vector<std::string> Names(const google::protobuf::RepeatedPtrField<v1::ObjectMatch>& m) {
  std::vector<std::string> out;
  for (const auto& x : m) out.push_back(x.object());
  return out;
}

TEST_F(Table2, BananaAffordsPickPlaceCutAndDrop) {
  EXPECT_EQ(Predicates("banana"), (std::set<std::string>{"PPObj", "cutObj", "dropObj"}));
  auto r = client_->GetAffordances("banana");
  ROAR_ASSERT_OK(r);
  for (const auto& a : r->affordances()) {
    EXPECT_EQ(a.provenance(), v1::PROVENANCE_KNOWN);
    EXPECT_DOUBLE_EQ(a.score(), 1.0);
    EXPECT_DOUBLE_EQ(a.confidence(), 0.5) << "one observation of weight 1: 1 - 2^-1";
    EXPECT_EQ(a.evidence().observation_count(), 1u);
    ASSERT_EQ(a.evidence().sources_size(), 1);
    EXPECT_EQ(a.evidence().sources(0).source(), v1::SOURCE_IMPORT);
  }
  // Known facts come in (action, role) order.
  EXPECT_EQ(r->affordances(0).action(), "cut");
  EXPECT_EQ(r->affordances(2).action(), "pick place");
}

TEST_F(Table2, KnifeCutsWithAndStirsWith) {
  EXPECT_EQ(Predicates("knife"), (std::set<std::string>{"cutWith", "stirWith"}));
}

TEST_F(Table2, AnUnknownObjectIsNotFoundByName) {
  auto r = client_->GetAffordances("unicorn");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("unicorn"), std::string::npos);
}

TEST_F(Table2, TheKnifeReplacesAMissingSpoon) {
  auto r = Substitutes("spoon", {"cucumber", "knife", "board", "bottle", "table"});
  EXPECT_EQ(
      std::vector<std::string>(r.required_predicates().begin(), r.required_predicates().end()),
      (std::vector<std::string>{"stirWith"}));
  ASSERT_EQ(Names(r.substitutes()), (std::vector<std::string>{"knife"}));
  const auto& ev = r.substitutes(0).evidence(0);
  EXPECT_EQ(ev.predicate(), "stirWith");
  EXPECT_EQ(ev.provenance(), v1::PROVENANCE_KNOWN);
  EXPECT_TRUE(r.unmet_predicates().empty());
  EXPECT_EQ(
      std::vector<std::string>(r.unknown_scene_objects().begin(), r.unknown_scene_objects().end()),
      (std::vector<std::string>{"bottle"}))
      << "an unknown scene object is reported, not fatal";
}

TEST_F(Table2, BananaAndCarrotBothReplaceTheCucumberRankedByEvidence) {
  auto r = Substitutes("cucumber", {"banana", "carrot", "knife", "board"});
  EXPECT_EQ(Names(r.substitutes()), (std::vector<std::string>{"banana", "carrot"}));
  EXPECT_DOUBLE_EQ(r.substitutes(0).rank(), r.substitutes(1).rank());
  // More evidence for the carrot's cutting raises its confidence and its rank:
  // rank = (product of score x confidence)^(1/n).
  Observe("carrot", "cut", "null", 1.0, 2.0, v1::SOURCE_EXECUTION);
  ASSERT_TRUE(WaitFor([&] {
    auto again = Substitutes("cucumber", {"banana", "carrot"});
    return again.substitutes_size() == 2 && again.substitutes(0).object() == "carrot";
  }));
  auto ranked = Substitutes("cucumber", {"banana", "carrot"});
  double expected = std::cbrt(0.5 * (1 - std::pow(2.0, -3.0)) * 0.5);
  EXPECT_NEAR(ranked.substitutes(0).rank(), expected, 1e-9);
  EXPECT_NEAR(ranked.substitutes(1).rank(), 0.5, 1e-9);
  // The knife is rejected with what it lacks.
  auto with_knife = Substitutes("cucumber", {"knife"});
  ASSERT_EQ(with_knife.rejected_size(), 1);
  EXPECT_EQ(with_knife.rejected(0).object(), "knife");
  EXPECT_EQ(with_knife.rejected(0).missing_size(), 3);
}

// The README's confidence formula is what the server serves: repeated
// executions raise a fact's confidence, a failure lowers it.
TEST_F(Table2, RepeatedExecutionsRaiseAFactsConfidenceAndAFailureLowersIt) {
  auto confidence_of_cut = [&](double* score) {
    auto r = client_->GetAffordances("banana");
    EXPECT_TRUE(r.ok()) << r.status();
    for (const auto& a : r->affordances()) {
      if (a.predicate() == "cutObj") {
        if (score != nullptr) *score = a.score();
        return a.confidence();
      }
    }
    return -1.0;
  };
  EXPECT_DOUBLE_EQ(confidence_of_cut(nullptr), 0.5) << "one import";
  Observe("banana", "cut", "null", 1.0, 1.0, v1::SOURCE_EXECUTION);
  ASSERT_TRUE(WaitFor([&] { return confidence_of_cut(nullptr) > 0.5; }));
  EXPECT_NEAR(confidence_of_cut(nullptr), 0.75, 1e-12);
  Observe("banana", "cut", "null", 1.0, 1.0, v1::SOURCE_EXECUTION);
  ASSERT_TRUE(WaitFor([&] { return confidence_of_cut(nullptr) > 0.75; }));
  EXPECT_NEAR(confidence_of_cut(nullptr), 0.875, 1e-12) << "each execution counts";
  Observe("banana", "cut", "null", 0.0, 1.0, v1::SOURCE_EXECUTION);
  ASSERT_TRUE(WaitFor([&] { return confidence_of_cut(nullptr) < 0.875; }));
  double score = 0;
  EXPECT_NEAR(confidence_of_cut(&score), 0.9375 * 0.25, 1e-12) << "(1 - 2^-4)(1 - 4 var)";
  EXPECT_NEAR(score, 0.75, 1e-12);
  // The SQL view says the same.
  auto q = Psql(db_,
                "SELECT round(confidence::numeric, 9) FROM roar.facts WHERE object = 'banana' "
                "AND action = 'cut' AND role = 'null'");
  ASSERT_EQ(q.exit_code, 0) << q.err;
  EXPECT_EQ(q.out, "0.234375000\n");
}

// Candidates holding every required predicate as a fact rank before those
// that rely on an inferred one, however sure the model is.
TEST_F(Table2, FactsOutrankPredictionsInTheRanking) {
  auto psql = Psql(db_,
                   "INSERT INTO roar.objects(name) VALUES ('ladle');"
                   "INSERT INTO roar.models(version, learner) VALUES (8, 'ha');"
                   "INSERT INTO roar.predictions VALUES (8, 'ladle', 'stir', 'with', 0.99, 0.99);"
                   "SELECT roar.activate_model(8);");
  ASSERT_EQ(psql.exit_code, 0) << psql.err;
  ASSERT_TRUE(WaitFor([&] {
    auto a = client_->GetAffordances("ladle");
    return a.ok() && a->affordances_size() == 1;
  }));
  auto r = Substitutes("spoon", {"ladle", "knife"});
  ASSERT_EQ(r.substitutes_size(), 2) << r.DebugString();
  EXPECT_EQ(r.substitutes(0).object(), "knife") << "a fact of confidence 0.5 first";
  EXPECT_EQ(r.substitutes(1).object(), "ladle");
  EXPECT_GT(r.substitutes(1).rank(), r.substitutes(0).rank()) << "though its rank is higher";
  EXPECT_EQ(r.substitutes(1).evidence(0).provenance(), v1::PROVENANCE_INFERRED);
}

// Predictions below 0.5 are candidates: stored, but served only to a read
// that asks for them, and then ranked after every likelier substitute, by
// probability x evidence bound.
TEST_F(Table2, CandidatesBelowOneHalfAreServedOnlyWhereAskedForAndRankLast) {
  auto psql = Psql(db_,
                   "INSERT INTO roar.objects(name) VALUES ('ladle'), ('whisk'), ('brick');"
                   "INSERT INTO roar.models(version, learner) VALUES (9, 'ha');"
                   "INSERT INTO roar.predictions VALUES"
                   " (9, 'ladle', 'stir', 'with', 0.3, 0.35),"  // bound 0.35 / 0.4
                   " (9, 'whisk', 'stir', 'with', 0.1, 0.7),"   // bound 0.7 / 0.8
                   " (9, 'whisk', 'cut', 'with', 0.6, 0.15),"
                   " (9, 'brick', 'stir', 'with', 0.02, 0.95);"
                   "SELECT roar.activate_model(9);");
  ASSERT_EQ(psql.exit_code, 0) << psql.err;
  ASSERT_TRUE(WaitFor([&] {
    auto a = client_->GetAffordances("whisk");
    return a.ok() && a->affordances_size() == 1;
  }));
  // By default GetAffordances lists the predictions likely to hold only.
  auto whisk = client_->GetAffordances("whisk");
  ROAR_ASSERT_OK(whisk);
  EXPECT_EQ(whisk->affordances(0).predicate(), "cutWith");
  auto ladle = client_->GetAffordances("ladle");
  ROAR_ASSERT_OK(ladle);
  EXPECT_EQ(ladle->affordances_size(), 0) << ladle->DebugString();
  // A min_score below 0.5 lists the candidates, as inferred, with their probability.
  v1::GetAffordancesRequest all;
  all.set_object("ladle");
  all.set_min_score(0);
  ladle = client_->GetAffordances(all);
  ROAR_ASSERT_OK(ladle);
  ASSERT_EQ(ladle->affordances_size(), 1);
  EXPECT_EQ(ladle->affordances(0).provenance(), v1::PROVENANCE_INFERRED);
  EXPECT_DOUBLE_EQ(ladle->affordances(0).score(), 0.3);

  v1::FindSubstitutesRequest req;
  req.set_missing_object("spoon");
  req.add_required_predicates("stirWith");
  for (const char* s : {"whisk", "brick", "ladle", "knife"}) req.add_scene_objects(s);
  auto r = client_->FindSubstitutes(req);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(Names(r->substitutes()), (std::vector<std::string>{"knife"})) << "default: >= 0.5";
  req.set_min_inferred_score(0.05);
  r = client_->FindSubstitutes(req);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(Names(r->substitutes()), (std::vector<std::string>{"knife", "ladle", "whisk"}))
      << "the fact first; then by probability x bound: 0.3 x 0.875 > 0.1 x 0.875";
  ASSERT_EQ(r->substitutes_size(), 3);
  EXPECT_NEAR(r->substitutes(1).rank(), 0.3 * 0.875, 1e-9);
  EXPECT_NEAR(r->substitutes(2).rank(), 0.1 * 0.875, 1e-9);
  ASSERT_EQ(r->rejected_size(), 1);
  EXPECT_EQ(r->rejected(0).object(), "brick");
  // A fact's threshold stays min_score: the knife's fact is not affected.
  req.set_min_inferred_score(0.2);
  r = client_->FindSubstitutes(req);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(Names(r->substitutes()), (std::vector<std::string>{"knife", "ladle"}));
  // FindObjects takes the same threshold.
  v1::FindObjectsRequest objects;
  objects.add_predicates("stirWith");
  for (const char* s : {"whisk", "ladle"}) objects.add_among(s);
  auto o = client_->FindObjects(objects);
  ROAR_ASSERT_OK(o);
  EXPECT_TRUE(o->matches().empty());
  objects.set_min_inferred_score(0.05);
  o = client_->FindObjects(objects);
  ROAR_ASSERT_OK(o);
  EXPECT_EQ(Names(o->matches()), (std::vector<std::string>{"ladle", "whisk"}));
  // Out of [0, 1] is refused, naming the field.
  req.set_min_inferred_score(1.5);
  auto bad = client_->FindSubstitutes(req);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("min_inferred_score"), std::string::npos) << bad.status();
}

TEST_F(Table2, WhenNothingQualifiesTheAnswerNamesTheUnmetPredicate) {
  // The knife cuts and stirs; the spoon in the scene only stirs.
  auto r = Substitutes("knife", {"spoon", "board", "banana"});
  EXPECT_TRUE(r.substitutes().empty());
  EXPECT_EQ(std::vector<std::string>(r.unmet_predicates().begin(), r.unmet_predicates().end()),
            (std::vector<std::string>{"cutWith"}));
}

TEST_F(Table2, RequiredPredicatesMayBeGivenAndMissingObjectsMayBeUnknown) {
  v1::FindSubstitutesRequest req;
  req.set_missing_object("spatula");  // never heard of
  req.add_required_predicates("stirWith");
  for (const char* s : {"spoon", "knife", "banana"}) req.add_scene_objects(s);
  req.set_limit(1);
  auto r = client_->FindSubstitutes(req);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(r->substitutes_size(), 1) << "limit";
  // Without required predicates an unknown missing object cannot be matched.
  req.clear_required_predicates();
  EXPECT_EQ(client_->FindSubstitutes(req).status().code(), absl::StatusCode::kNotFound);
}

TEST_F(Table2, FindObjectsHoldingPredicates) {
  v1::FindObjectsRequest req;
  req.add_predicates("cutWith");
  auto r = client_->FindObjects(req);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(Names(r->matches()), (std::vector<std::string>{"cleaver", "knife"}));
  req.add_predicates("stirWith");
  r = client_->FindObjects(req);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(Names(r->matches()), (std::vector<std::string>{"knife"}));
  req.add_among("spoon");
  req.add_among("frying pan");
  r = client_->FindObjects(req);
  ROAR_ASSERT_OK(r);
  EXPECT_TRUE(r->matches().empty());
  EXPECT_EQ(r->unknown_objects_size(), 1);
}

TEST_F(Table2, ScoreRelationsReportsKnownAndUnknownCells) {
  v1::ScoreRelationsRequest req;
  auto add = [&](const char* o, const char* a, const char* r) {
    auto* c = req.add_cells();
    c->set_object(o);
    c->set_action(a);
    c->set_role(r);
  };
  add("knife", "stir", "with");
  add("knife", "cut", "null");
  add("unicorn", "fly", "null");
  auto r = client_->ScoreRelations(req);
  ROAR_ASSERT_OK(r);
  ASSERT_EQ(r->scores_size(), 3);
  EXPECT_EQ(r->scores(0).provenance(), v1::PROVENANCE_KNOWN);
  EXPECT_EQ(r->scores(0).predicate(), "stirWith");
  EXPECT_DOUBLE_EQ(r->scores(0).score(), 1.0);
  EXPECT_EQ(r->scores(1).provenance(), v1::PROVENANCE_UNKNOWN);
  EXPECT_EQ(r->scores(1).predicate(), "cutObj");
  EXPECT_EQ(r->scores(2).provenance(), v1::PROVENANCE_UNKNOWN) << "unknown is not an error";
}

TEST_F(Table2, TheActiveModelsPredictionsAreServedAsInferred) {
  // A model trained elsewhere, stored and activated with plain SQL.
  auto psql = Psql(db_,
                   "INSERT INTO roar.models(version, learner) VALUES (7, 'ha');"
                   "INSERT INTO roar.predictions VALUES (7, 'spoon', 'cut', 'with', 0.7, 0.8),"
                   " (7, 'knife', 'stir', 'with', 0.1, 0.9);"  // a known cell: the fact wins
                   "SELECT roar.activate_model(7);");
  ASSERT_EQ(psql.exit_code, 0) << psql.err;
  ASSERT_TRUE(WaitFor([&] { return Predicates("spoon").count("cutWith") == 1; }));
  auto r = client_->GetAffordances("spoon");
  ROAR_ASSERT_OK(r);
  ASSERT_EQ(r->affordances_size(), 2);
  EXPECT_EQ(r->affordances(0).provenance(), v1::PROVENANCE_KNOWN) << "known facts first";
  EXPECT_EQ(r->affordances(1).predicate(), "cutWith");
  EXPECT_EQ(r->affordances(1).provenance(), v1::PROVENANCE_INFERRED);
  EXPECT_EQ(r->affordances(1).model_version(), 7);
  EXPECT_DOUBLE_EQ(r->affordances(1).confidence(), 0.8);
  EXPECT_EQ(Predicates("spoon", /*known_only=*/true), (std::set<std::string>{"stirWith"}));
  auto knife = client_->GetAffordances("knife");
  ROAR_ASSERT_OK(knife);
  for (const auto& a : knife->affordances()) EXPECT_EQ(a.provenance(), v1::PROVENANCE_KNOWN);
  // The spoon now substitutes the knife, through inferred knowledge only.
  auto subs = Substitutes("knife", {"spoon"});
  EXPECT_EQ(Names(subs.substitutes()), (std::vector<std::string>{"spoon"}));
  v1::FindSubstitutesRequest known_only;
  known_only.set_missing_object("knife");
  known_only.add_scene_objects("spoon");
  known_only.set_include_inferred(false);
  auto none = client_->FindSubstitutes(known_only);
  ROAR_ASSERT_OK(none);
  EXPECT_TRUE(none->substitutes().empty());
}

TEST_F(Table2, BadInputIsInvalidArgumentNamingTheField) {
  auto expect = [](const absl::Status& s, const std::string& field) {
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
    EXPECT_NE(s.message().find(field), std::string::npos) << s;
  };
  expect(client_->GetAffordances("").status(), "object");
  v1::GetAffordancesRequest ga;
  ga.set_object("knife");
  ga.set_min_score(1.5);
  expect(client_->GetAffordances(ga).status(), "min_score");
  ga.set_min_score(0);
  ga.set_min_confidence(std::nan(""));
  expect(client_->GetAffordances(ga).status(), "min_confidence");
  v1::FindObjectsRequest fo;
  expect(client_->FindObjects(fo).status(), "predicates");
  fo.add_predicates("flyWith");
  expect(client_->FindObjects(fo).status(), "predicates[0]: unknown predicate 'flyWith'");
  v1::FindSubstitutesRequest fs;
  fs.set_missing_object("spoon");
  fs.add_scene_objects("knife");
  fs.add_scene_objects(" padded");
  expect(client_->FindSubstitutes(fs).status(), "scene_objects[1]");
  fs.clear_scene_objects();
  for (int i = 0; i < 51; ++i) fs.add_scene_objects("o" + std::to_string(i));
  expect(client_->FindSubstitutes(fs).status(), "limit of 50");
  v1::ScoreRelationsRequest sr;
  sr.add_cells()->set_object("knife");
  expect(client_->ScoreRelations(sr).status(), "cells[0].action");
  // The server keeps serving after bad requests.
  EXPECT_EQ(Predicates("knife").size(), 2u);
}

TEST_F(Table2, WatchStreamsChangesAndResumesFromARevision) {
  auto stream = client_->Watch(v1::WatchAffordancesRequest{});
  v1::AffordanceChange hello;
  ASSERT_TRUE(stream->Next(&hello));
  EXPECT_EQ(hello.kind(), v1::CHANGE_KIND_HELLO);
  Observe("banana", "stir", "with", 0.4, 1.0, v1::SOURCE_MANUAL);
  v1::AffordanceChange change;
  ASSERT_TRUE(stream->Next(&change));
  EXPECT_EQ(change.kind(), v1::CHANGE_KIND_FACTS);
  EXPECT_EQ(change.object(), "banana");
  EXPECT_EQ(change.revision(), hello.revision() + 1);
  EXPECT_EQ(change.affordances_size(), 4);
  stream->Cancel();
  while (stream->Next(&change)) {
  }
  // Missed changes are delivered on resumption.
  Observe("carrot", "stir", "with", 0.4, 1.0, v1::SOURCE_MANUAL);
  ASSERT_TRUE(WaitFor([&] { return server_->revision() >= hello.revision() + 2; }));
  v1::WatchAffordancesRequest resume;
  resume.set_from_revision(hello.revision() + 1);
  resume.set_server_instance(hello.server_instance());
  auto again = client_->Watch(resume);
  ASSERT_TRUE(again->Next(&change));
  EXPECT_EQ(change.kind(), v1::CHANGE_KIND_HELLO);
  ASSERT_TRUE(again->Next(&change));
  EXPECT_EQ(change.object(), "carrot");
  again->Cancel();
  while (again->Next(&change)) {
  }
  // A revision older than the log keeps (8 changes here) is refused clearly.
  for (int i = 0; i < 10; ++i)
    Observe("o" + std::to_string(i), "stir", "with", 1, 1, v1::SOURCE_MANUAL);
  ASSERT_TRUE(WaitFor([&] { return server_->revision() >= hello.revision() + 12; }));
  auto old = client_->Watch(resume);
  EXPECT_FALSE(old->Next(&change));
  absl::Status s = old->Finish();
  EXPECT_EQ(s.code(), absl::StatusCode::kOutOfRange);
  EXPECT_NE(s.message().find("too old"), std::string::npos) << s;
  // So is a revision of another server instance.
  resume.set_server_instance("0000000000000000");
  auto other = client_->Watch(resume);
  EXPECT_FALSE(other->Next(&change));
  EXPECT_EQ(other->Finish().code(), absl::StatusCode::kOutOfRange);
}

}  // namespace
}  // namespace roar::server
