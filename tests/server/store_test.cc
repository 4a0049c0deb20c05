// The store (db/store.h) against a real database: what Observe stores and
// answers (keys, idempotent request ids, entities and predicates made on
// first use, all or nothing), features, predicate administration, paging of
// the listings, and the read model's loading connection.
#include "db/store.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <pqxx/pqxx>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "roar/server/migrations.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::FreshDatabase;
using roar::testing::WaitFor;

using Clock = std::chrono::system_clock;

Clock::time_point Soon() { return Clock::now() + std::chrono::seconds(30); }

v1::Observation Obs(const std::string& object, const std::string& action,
                    const std::string& role, double score,
                    v1::Source source = v1::SOURCE_MANUAL) {
  v1::Observation o;
  o.set_object(object);
  o.set_action(action);
  o.set_role(role);
  o.set_score(score);
  o.set_source(source);
  return o;
}

v1::ObserveRequest Request(const std::string& id, std::vector<v1::Observation> observations) {
  v1::ObserveRequest r;
  r.set_request_id(id);
  for (auto& o : observations) *r.add_observations() = std::move(o);
  return r;
}

// A migrated database of its own, its site named, and a store over it.
class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto migrated = ApplyMigrations(db_);
    ASSERT_TRUE(migrated.ok()) << migrated.status();
    ROAR_ASSERT_OK(ConfigureSite(db_, "kitchen"));
    StoreOptions options;
    options.connections = 2;
    options.max_batch = 4;
    store_ = std::make_unique<Store>(db_, options);
  }

  // The value of one SQL query (one row, one column).
  std::string Sql(const std::string& query) {
    pqxx::connection c(db_);
    pqxx::read_transaction tx(c);
    return tx.exec1(query)[0].c_str();
  }
  int64_t Count(const std::string& table) {
    return std::stoll(Sql("SELECT count(*) FROM roar." + table));
  }
  std::vector<std::string> Names(v1::EntityKind kind, const std::string& prefix = "") {
    v1::ListEntitiesRequest r;
    r.set_kind(kind);
    r.set_prefix(prefix);
    auto listed = store_->ListEntities(r, Soon());
    EXPECT_TRUE(listed.ok()) << listed.status();
    if (!listed.ok()) return {};
    return {listed->names().begin(), listed->names().end()};
  }

  std::string db_ = FreshDatabase();
  std::unique_ptr<Store> store_;
};

TEST_F(StoreTest, ObserveStoresTheBatchAndAnswersWithItsKeys) {
  auto heavy = Obs("knife", "cut", "with", 0.9, v1::SOURCE_TEXT);
  heavy.set_weight(2.5);
  heavy.set_author("reader");
  auto answered = store_->Observe(
      Request("r1", {Obs("knife", "cut", "with", 1.0), heavy, Obs("cup", "pour", "from", 0.0)}),
      Soon());
  ASSERT_TRUE(answered.ok()) << answered.status();
  EXPECT_FALSE(answered->replayed());
  ASSERT_EQ(answered->keys_size(), 3);
  std::set<int64_t> ids;
  for (const auto& k : answered->keys()) {
    EXPECT_EQ(k.site(), "kitchen");
    ids.insert(k.id());
  }
  EXPECT_EQ(ids.size(), 3u) << "every observation has a key of its own";
  EXPECT_GT(answered->committed_at().seconds(), 0);

  EXPECT_EQ(Count("observations"), 3);
  const std::string second = std::to_string(answered->keys(1).id());
  EXPECT_EQ(Sql("SELECT score::text || ' ' || weight::text || ' ' || source::text || ' ' || author::text "
                "FROM roar.observations WHERE id = " + second),
            "0.9 2.5 text reader");
  // Unset: weight 1, author anonymous.
  const std::string first = std::to_string(answered->keys(0).id());
  EXPECT_EQ(Sql("SELECT weight::text || ' ' || source::text || ' ' || author::text FROM roar.observations "
                "WHERE id = " + first),
            "1 manual anonymous");
}

TEST_F(StoreTest, ARequestIdIsStoredOnceAndItsAnswerReplayed) {
  const auto request = Request("once", {Obs("knife", "cut", "with", 1.0), Obs("fork", "eat", "with", 1.0)});
  auto first = store_->Observe(request, Soon());
  ASSERT_TRUE(first.ok()) << first.status();
  auto again = store_->Observe(request, Soon());
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(again->replayed());
  ASSERT_EQ(again->keys_size(), first->keys_size());
  for (int i = 0; i < first->keys_size(); ++i) {
    EXPECT_EQ(again->keys(i).id(), first->keys(i).id());
    EXPECT_EQ(again->keys(i).site(), first->keys(i).site());
  }
  EXPECT_EQ(again->committed_at().seconds(), first->committed_at().seconds());
  EXPECT_EQ(Count("observations"), 2) << "a replay stores nothing";
}

TEST_F(StoreTest, EntitiesAreMadeOnFirstUseAndListedByPrefixAndPage) {
  ROAR_ASSERT_OK(store_->Observe(Request("r", {Obs("knife", "cut", "with", 1.0),
                                               Obs("kettle", "boil", "in", 1.0),
                                               Obs("cup", "pour", "beside", 1.0)}),
                                 Soon()));
  EXPECT_EQ(Names(v1::ENTITY_KIND_OBJECT), (std::vector<std::string>{"cup", "kettle", "knife"}));
  EXPECT_EQ(Names(v1::ENTITY_KIND_OBJECT, "k"), (std::vector<std::string>{"kettle", "knife"}));
  EXPECT_EQ(Names(v1::ENTITY_KIND_ACTION), (std::vector<std::string>{"boil", "cut", "pour"}));
  // The schema comes with the common roles ("in", "with", ...); a new one is added.
  const std::vector<std::string> roles = Names(v1::ENTITY_KIND_ROLE);
  for (const char* role : {"beside", "in", "with"}) {
    EXPECT_NE(std::find(roles.begin(), roles.end(), role), roles.end()) << role;
  }
  EXPECT_EQ(Names(v1::ENTITY_KIND_ROLE, "bes"), std::vector<std::string>{"beside"});

  // Pages of two: the token is where the next page starts.
  std::vector<std::string> paged;
  v1::ListEntitiesRequest r;
  r.set_kind(v1::ENTITY_KIND_OBJECT);
  r.set_page_size(2);
  int pages = 0;
  do {
    auto page = store_->ListEntities(r, Soon());
    ASSERT_TRUE(page.ok()) << page.status();
    EXPECT_LE(page->names_size(), 2);
    paged.insert(paged.end(), page->names().begin(), page->names().end());
    r.set_page_token(page->next_page_token());
    ++pages;
  } while (!r.page_token().empty() && pages < 10);
  EXPECT_EQ(pages, 2);
  EXPECT_EQ(paged, (std::vector<std::string>{"cup", "kettle", "knife"}));

  v1::ListEntitiesRequest no_kind;
  auto refused = store_->ListEntities(no_kind, Soon());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  r.set_page_size(10001);
  EXPECT_EQ(store_->ListEntities(r, Soon()).status().code(), absl::StatusCode::kInvalidArgument);
}

// A bad observation refuses the whole batch, naming the field; nothing of it
// is stored.
TEST_F(StoreTest, ABadObservationNamesItsFieldAndNothingIsStored) {
  struct Case {
    v1::ObserveRequest request;
    std::string field;
  };
  auto unsourced = Obs("knife", "cut", "with", 1.0, v1::SOURCE_UNSPECIFIED);
  auto weightless = Obs("knife", "cut", "with", 1.0);
  weightless.set_weight(0);
  std::vector<Case> cases = {
      {Request("a", {Obs("knife", "cut", "with", 1.0), Obs("knife", "cut", "with", 1.5)}),
       "observations[1].score"},
      {Request("b", {Obs("knife", "", "with", 1.0)}), "observations[0].action"},
      {Request("c", {Obs("knife", "cut", "with", 1.0), unsourced}), "observations[1].source"},
      {Request("d", {weightless}), "observations[0].weight"},
      {Request("", {Obs("knife", "cut", "with", 1.0)}), "request_id"},
      {Request("e", {}), "observations"},
      {Request("f", std::vector<v1::Observation>(5, Obs("knife", "cut", "with", 1.0))),
       "observations"},  // over max_batch (4)
  };
  for (const auto& c : cases) {
    auto refused = store_->Observe(c.request, Soon());
    ASSERT_FALSE(refused.ok()) << c.field;
    EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument) << refused.status();
    EXPECT_NE(refused.status().message().find(c.field), std::string::npos) << refused.status();
  }
  EXPECT_EQ(Count("observations"), 0);
  EXPECT_EQ(Count("objects"), 0);
  EXPECT_EQ(Count("requests"), 0);
}

TEST_F(StoreTest, PredicatesGivenWithObservationsAreDefinedAndHeldToTheirName) {
  auto named = Obs("knife", "cut", "with", 1.0);
  named.set_predicate("can_cut_with");
  ROAR_ASSERT_OK(store_->Observe(Request("p1", {named}), Soon()));
  v1::ListPredicatesRequest list;
  auto predicates = store_->ListPredicates(list, Soon());
  ASSERT_TRUE(predicates.ok()) << predicates.status();
  ASSERT_EQ(predicates->predicates_size(), 1);
  EXPECT_EQ(predicates->predicates(0).name(), "can_cut_with");
  EXPECT_EQ(predicates->predicates(0).action(), "cut");
  EXPECT_EQ(predicates->predicates(0).role(), "with");

  // Another name for the same cell, in a later request or in the same one.
  auto renamed = Obs("fork", "cut", "with", 1.0);
  renamed.set_predicate("slices_with");
  auto later = store_->Observe(Request("p2", {renamed}), Soon());
  EXPECT_EQ(later.status().code(), absl::StatusCode::kInvalidArgument) << later.status();
  EXPECT_NE(later.status().message().find("can_cut_with"), std::string::npos) << later.status();
  auto same = store_->Observe(Request("p3", {named, renamed}), Soon());
  EXPECT_EQ(same.status().code(), absl::StatusCode::kInvalidArgument) << same.status();
  EXPECT_NE(same.status().message().find("observations[1].predicate"), std::string::npos)
      << same.status();
  EXPECT_EQ(Count("observations"), 1);
}

TEST_F(StoreTest, DefinePredicateCreatesRenamesAndRefusesATakenName) {
  v1::DefinePredicateRequest define;
  define.mutable_predicate()->set_name("pourable");
  define.mutable_predicate()->set_action("pour");
  define.mutable_predicate()->set_role("from");
  auto created = store_->DefinePredicate(define, Soon());
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_TRUE(created->created());
  define.mutable_predicate()->set_name("pours_from");
  auto renamed = store_->DefinePredicate(define, Soon());
  ASSERT_TRUE(renamed.ok()) << renamed.status();
  EXPECT_FALSE(renamed->created());
  EXPECT_EQ(Sql("SELECT name FROM roar.predicates WHERE action = 'pour' AND role = 'from'"),
            "pours_from");

  v1::DefinePredicateRequest taken;
  taken.mutable_predicate()->set_name("pours_from");
  taken.mutable_predicate()->set_action("pour");
  taken.mutable_predicate()->set_role("into");
  auto refused = store_->DefinePredicate(taken, Soon());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kAlreadyExists) << refused.status();
  EXPECT_EQ(Count("predicates"), 1);
}

TEST_F(StoreTest, FeaturesAreSetReplacedAndRead) {
  v1::SetFeaturesRequest set;
  set.set_object("mug");
  (*set.mutable_features())["volume_l"] = 0.3;
  (*set.mutable_features())["mass_kg"] = 0.25;
  auto stored = store_->SetFeatures(set, Soon());
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_EQ(stored->features().size(), 2u);

  v1::SetFeaturesRequest replace;
  replace.set_object("mug");
  replace.set_replace(true);
  (*replace.mutable_features())["mass_kg"] = 0.3;
  auto replaced = store_->SetFeatures(replace, Soon());
  ASSERT_TRUE(replaced.ok()) << replaced.status();
  ASSERT_EQ(replaced->features().size(), 1u);
  EXPECT_DOUBLE_EQ(replaced->features().at("mass_kg"), 0.3);

  v1::GetFeaturesRequest get;
  get.add_objects("mug");
  get.add_objects("teapot");
  auto read = store_->GetFeatures(get, Soon());
  ASSERT_TRUE(read.ok()) << read.status();
  ASSERT_EQ(read->objects_size(), 1);
  EXPECT_EQ(read->objects(0).object(), "mug");
  EXPECT_EQ(read->objects(0).features().size(), 1u);
  ASSERT_EQ(read->unknown_objects_size(), 1);
  EXPECT_EQ(read->unknown_objects(0), "teapot");

  v1::SetFeaturesRequest infinite;
  infinite.set_object("mug");
  (*infinite.mutable_features())["mass_kg"] = std::numeric_limits<double>::infinity();
  auto refused = store_->SetFeatures(infinite, Soon());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("features[mass_kg]"), std::string::npos)
      << refused.status();
}

TEST_F(StoreTest, APassedDeadlineAsksNothing) {
  auto late = store_->Observe(Request("late", {Obs("knife", "cut", "with", 1.0)}),
                              Clock::now() - std::chrono::seconds(1));
  EXPECT_EQ(late.status().code(), absl::StatusCode::kDeadlineExceeded) << late.status();
  EXPECT_EQ(Count("observations"), 0);
}

// The read model's connection loads what was stored (the belief of each cell
// and the predicate names) and hears of each write.
TEST_F(StoreTest, TheFeedConnectionLoadsWhatWasStoredAndHearsOfWrites) {
  auto feed = FeedConnection::Open(db_);
  ASSERT_TRUE(feed.ok()) << feed.status();
  auto named = Obs("knife", "cut", "with", 0.8);
  named.set_predicate("can_cut_with");
  ROAR_ASSERT_OK(
      store_->Observe(Request("f1", {named, Obs("cup", "pour", "from", 1.0)}), Soon()));

  std::vector<std::string> heard;
  EXPECT_TRUE(WaitFor([&] {
    auto taken = (*feed)->TakeNotifications();
    if (!taken.ok()) return false;
    heard.insert(heard.end(), taken->begin(), taken->end());
    return !heard.empty();
  })) << "no notification of the write";

  auto all = (*feed)->LoadAll();
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->objects.size(), 2u);
  auto knife = std::find_if(all->objects.begin(), all->objects.end(),
                            [](const LoadedObject& o) { return o.name == "knife"; });
  ASSERT_NE(knife, all->objects.end());
  ASSERT_EQ(knife->facts.size(), 1u);
  EXPECT_EQ(knife->facts[0].action, "cut");
  EXPECT_EQ(knife->facts[0].role, "with");
  EXPECT_DOUBLE_EQ(knife->facts[0].belief.score, 0.8);
  EXPECT_EQ(knife->facts[0].belief.observation_count, 1u);
  ASSERT_EQ(all->predicates.size(), 1u);
  EXPECT_EQ(std::get<2>(all->predicates[0]), "can_cut_with");
  EXPECT_EQ(all->model_version, 0);

  auto changed = (*feed)->LoadChanged({"cup", "spoon"});
  ASSERT_TRUE(changed.ok()) << changed.status();
  ASSERT_EQ(changed->objects.size(), 1u) << "an unknown name is left out";
  EXPECT_EQ(changed->objects[0].name, "cup");
  EXPECT_EQ(changed->objects[0].facts.size(), 1u);

  // Some cells only: those asked, grouped per object; a cell without
  // evidence (and an unknown object) gives nothing.
  ROAR_ASSERT_OK(store_->Observe(
      Request("f2", {Obs("knife", "stir", "with", 0.4), Obs("knife", "stir", "with", 0.6)}),
      Soon()));
  auto cells = (*feed)->LoadCells({{"knife", "stir", "with"},
                                   {"knife", "peel", "with"},
                                   {"cup", "pour", "from"},
                                   {"unicorn", "cut", "with"}});
  ASSERT_TRUE(cells.ok()) << cells.status();
  ASSERT_EQ(cells->size(), 2u);
  EXPECT_EQ((*cells)[0].name, "cup");
  ASSERT_EQ((*cells)[1].name, "knife");
  ASSERT_EQ((*cells)[1].facts.size(), 1u) << "knife's cut with was not asked for";
  EXPECT_EQ((*cells)[1].facts[0].action, "stir");
  EXPECT_EQ((*cells)[1].facts[0].belief.observation_count, 1u)
      << "the newest statement of the cell, as the view has it";
}

// A full load is fetched in chunks (db/store.cc): what it streams is the same
// however the rows fall across chunks, each object's facts in one call, and
// an active model's predictions grouped by object.
TEST_F(StoreTest, TheFullLoadStreamsEveryObjectOnceAcrossChunks) {
  {
    // 1,500 objects x 7 cells (10,500 rows: more than a chunk of 10,000,
    // with an object across the boundary), half as executions (two each),
    // 20 objects without evidence, and a model predicting 3 cells of 1,200.
    pqxx::connection c(db_);
    pqxx::work w(c);
    w.exec("INSERT INTO roar.objects(name) SELECT 'o' || lpad(i::text, 4, '0')"
           " FROM generate_series(0, 1519) i");
    w.exec("INSERT INTO roar.actions(name) SELECT 'a' || j FROM generate_series(0, 6) j");
    w.exec("INSERT INTO roar.observations(object, action, role, score, source)"
           " SELECT 'o' || lpad(i::text, 4, '0'), 'a' || j, 'with', 1,"
           "        CASE WHEN j % 2 = 0 THEN 'execution' ELSE 'manual' END"
           "   FROM generate_series(0, 1499) i, generate_series(0, 6) j,"
           "        generate_series(1, CASE WHEN j % 2 = 0 THEN 2 ELSE 1 END) k");
    w.exec("INSERT INTO roar.models(version, learner) VALUES (1, 'ha')");
    w.exec("INSERT INTO roar.predictions(model_version, object, action, role, score, confidence)"
           " SELECT 1, 'o' || lpad(i::text, 4, '0'), 'a' || j, 'null', 0.5, 0.5"
           "   FROM generate_series(0, 1199) i, generate_series(0, 2) j");
    w.exec("SELECT roar.activate_model(1)");
    w.commit();
  }
  auto feed = FeedConnection::Open(db_);
  ASSERT_TRUE(feed.ok()) << feed.status();
  std::set<std::string> objects, with_facts, predicted;
  size_t facts = 0, predictions = 0, predicates_calls = 0;
  bool bad_fact = false, bad_group = false;
  int64_t model = -1;
  FeedConnection::LoadSink sink{
      .predicates = [&](PredicateRows&&) { ++predicates_calls; },
      .object = [&](std::string&& name) { objects.insert(std::move(name)); },
      .facts =
          [&](LoadedObject&& o) {
            if (!with_facts.insert(o.name).second) bad_group = true;  // called twice
            facts += o.facts.size();
            for (const auto& f : o.facts) {
              const bool execution = (f.action[1] - '0') % 2 == 0;
              if (f.belief.observation_count != (execution ? 2u : 1u)) bad_fact = true;
            }
          },
      .model = [&](int64_t version) { model = version; },
      .predictions =
          [&](std::vector<CellPrediction>&& of_object) {
            if (!predicted.insert(of_object.front().object).second) bad_group = true;
            for (const auto& p : of_object)
              if (p.object != of_object.front().object) bad_group = true;
            predictions += of_object.size();
          },
  };
  ROAR_ASSERT_OK((*feed)->LoadAll(sink));
  EXPECT_EQ(predicates_calls, 1u);
  EXPECT_EQ(objects.size(), 1520u);
  EXPECT_EQ(with_facts.size(), 1500u);
  EXPECT_EQ(facts, 1500u * 7);
  EXPECT_FALSE(bad_fact) << "an execution cell counts its two executions, a statement one";
  EXPECT_FALSE(bad_group) << "an object came in two calls";
  EXPECT_EQ(model, 1);
  EXPECT_EQ(predicted.size(), 1200u);
  EXPECT_EQ(predictions, 3600u);
}

// An Observe whose write the read model did not serve within the bound is
// answered anyway (it is committed) and counted as unserved.
TEST_F(StoreTest, AWriteNotServedWithinTheBoundIsAnsweredAndCounted) {
  WriteFence fence("test-instance");  // no read model covers it here
  StoreOptions options;
  options.connections = 1;
  options.fence = &fence;
  options.served_wait = std::chrono::milliseconds(0);
  Store fenced(db_, options);
  for (int i = 0; i < 3; ++i) {
    auto r = fenced.Observe(Request("u" + std::to_string(i), {Obs("knife", "cut", "with", 1.0)}),
                            Soon());
    ROAR_ASSERT_OK(r);
  }
  EXPECT_EQ(fence.timeouts(), 3u) << "each answer counted as unserved (roar_observe_unserved_total)";
  EXPECT_EQ(Count("observations"), 3) << "answered unserved, but stored";
  EXPECT_EQ(fence.served_latency().count, 0u) << "not served yet";
  // A reload covers every committed write: each is counted once, then gone.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(fence.CommittedSoFar().size(), 3u);
  fence.Covered(fence.CommittedSoFar());
  EXPECT_EQ(fence.served_latency().count, 3u);
  EXPECT_GE(fence.served_latency().sum, 3 * 0.02) << "counted from the commit, not the answer";
  EXPECT_TRUE(fence.CommittedSoFar().empty());
}

// The fence's commit -> served histogram (roar_observe_served_seconds).
TEST(WriteFenceTest, CountsCommitToServedOncePerWrite) {
  WriteFence fence("i");
  // Served after its commit.
  const uint64_t late = fence.Issue();
  fence.Committed(late);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  fence.Covered({late});
  EXPECT_TRUE(fence.Wait(late, std::chrono::steady_clock::now()));
  // Covered before its writer saw the commit: 0.
  const uint64_t early = fence.Issue();
  fence.Covered({early});
  fence.Committed(early);
  fence.Covered({early});  // a reload covering it again counts nothing
  EXPECT_TRUE(fence.Wait(early, std::chrono::steady_clock::now()));
  LatencyHistogram h = fence.served_latency();
  ASSERT_EQ(h.counts.size(), h.bounds.size() + 1);
  EXPECT_EQ(h.count, 2u);
  EXPECT_EQ(h.counts[0], 1u) << "the early one, in the first bucket";
  EXPECT_GE(h.sum, 0.03) << "the late one waited at least 30 ms";
  EXPECT_GE(h.Quantile(1.0), 0.025) << "its bucket is above 25 ms";
  EXPECT_LE(h.Quantile(0.5), 0.001);
}

TEST(LatencyHistogramTest, QuantilesInterpolateWithinTheirBucket) {
  LatencyHistogram h{.bounds = {0.01, 0.02, 0.05}, .counts = {50, 0, 50, 0}, .count = 100};
  EXPECT_DOUBLE_EQ(h.Quantile(0.25), 0.005);
  EXPECT_DOUBLE_EQ(h.Quantile(0.5), 0.01);
  EXPECT_DOUBLE_EQ(h.Quantile(0.75), 0.035);
  EXPECT_DOUBLE_EQ(h.Quantile(1), 0.05);
  h.counts = {0, 0, 0, 10};
  h.count = 10;
  EXPECT_DOUBLE_EQ(h.Quantile(0.99), 0.05) << "above every bound: the highest";
  EXPECT_DOUBLE_EQ(LatencyHistogram{}.Quantile(0.5), 0);
}

}  // namespace
}  // namespace roar::server
