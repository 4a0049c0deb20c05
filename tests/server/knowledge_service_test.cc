// KnowledgeService through a real server: durable, idempotent writes; entity
// creation; predicates; features; listing; bad input never writes anything.
#include <grpcpp/grpcpp.h>

#include <pqxx/pqxx>
#include <thread>

#include "roar/client/client.h"
#include "roar/v1/knowledge.grpc.pb.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::FreshDatabase;
using roar::testing::WaitFor;

v1::Observation Obs(const std::string& object, const std::string& action, const std::string& role,
                    double score, v1::Source source = v1::SOURCE_MANUAL) {
  v1::Observation o;
  o.set_object(object);
  o.set_action(action);
  o.set_role(role);
  o.set_score(score);
  o.set_source(source);
  return o;
}

class Knowledge : public ::testing::Test {
 protected:
  void SetUp() override { Start(); }
  void Start() {
    auto options = roar::testing::ServerOptionsFor(db_);
    options.max_batch = 100;
    auto s = Server::Start(options);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
  }
  int64_t Count(const std::string& sql) {
    pqxx::connection c(db_);
    pqxx::work w(c);
    return w.exec1(sql)[0].as<int64_t>();
  }
  std::string db_ = FreshDatabase();
  std::unique_ptr<Server> server_;
  std::unique_ptr<Client> client_;
};

TEST_F(Knowledge, ObserveIsDurableAndCreatesEntitiesOnFirstUse) {
  v1::ObserveRequest req;
  req.set_request_id("batch-1");
  *req.add_observations() = Obs("banana", "peel", "null", 1.0);
  *req.add_observations() = Obs("knife", "peel", "with", 0.9);
  req.mutable_observations(1)->set_weight(2.5);
  req.mutable_observations(1)->set_author("tester");
  auto r = client_->Observe(req);
  ROAR_ASSERT_OK(r);
  EXPECT_FALSE(r->replayed());
  ASSERT_EQ(r->keys_size(), 2);
  EXPECT_EQ(r->keys(0).site(), "local");
  EXPECT_LT(r->keys(0).id(), r->keys(1).id()) << "keys in request order";
  // Acknowledged means committed: a fresh connection sees the rows.
  EXPECT_EQ(Count("SELECT count(*) FROM roar.observations WHERE request_id = 'batch-1'"), 2);
  EXPECT_EQ(Count("SELECT count(*) FROM roar.actions WHERE name = 'peel'"), 1);
  EXPECT_EQ(Count("SELECT count(*) FROM roar.observations WHERE author = 'tester' AND weight = 2.5 "
                  "AND id = " +
                  std::to_string(r->keys(1).id())),
            1);
}

TEST_F(Knowledge, ARetriedRequestIdIsStoredOnceAlsoAcrossRestarts) {
  v1::ObserveRequest req;
  req.set_request_id("retry-me");
  *req.add_observations() = Obs("cup", "pour", "from", 1.0);
  auto first = client_->Observe(req);
  ROAR_ASSERT_OK(first);
  auto second = client_->Observe(req);
  ROAR_ASSERT_OK(second);
  EXPECT_TRUE(second->replayed());
  EXPECT_EQ(second->keys(0).id(), first->keys(0).id());
  server_->Shutdown();
  server_.reset();
  Start();
  auto third = client_->Observe(req);
  ROAR_ASSERT_OK(third);
  EXPECT_TRUE(third->replayed());
  EXPECT_EQ(third->keys(0).id(), first->keys(0).id());
  EXPECT_EQ(Count("SELECT count(*) FROM roar.observations"), 1);
  // Everything is still there after the restart.
  auto a = client_->GetAffordances("cup");
  ROAR_ASSERT_OK(a);
  EXPECT_EQ(a->affordances_size(), 1);
}

TEST_F(Knowledge, ConcurrentRetriesOfOneRequestStoreItOnce) {
  v1::ObserveRequest req;
  req.set_request_id("concurrent");
  for (int i = 0; i < 20; ++i)
    *req.add_observations() = Obs("o" + std::to_string(i), "lift", "null", 1);
  std::vector<std::thread> threads;
  std::atomic<int> ok{0}, replayed{0};
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      auto r = client_->Observe(req);
      if (r.ok()) {
        ++ok;
        if (r->replayed()) ++replayed;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(ok, 4);
  EXPECT_EQ(replayed, 3);
  EXPECT_EQ(Count("SELECT count(*) FROM roar.observations"), 20);
}

TEST_F(Knowledge, BadObservationsAreRejectedNamingTheFieldAndNothingIsWritten) {
  auto expect = [&](v1::ObserveRequest req, const std::string& field) {
    if (req.request_id().empty() && field != "request_id") req.set_request_id("bad");
    auto r = client_->Observe(req);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << field << ": " << r.status();
    EXPECT_NE(r.status().message().find(field), std::string::npos) << r.status();
  };
  auto with = [](std::vector<v1::Observation> obs) {
    v1::ObserveRequest req;
    req.set_request_id("bad");
    for (auto& o : obs) *req.add_observations() = o;
    return req;
  };
  {
    // roar::Client fills in a missing request id; a raw stub can omit it.
    auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
    auto stub = v1::KnowledgeService::NewStub(channel);
    v1::ObserveRequest no_id;
    *no_id.add_observations() = Obs("a", "b", "null", 1);
    v1::ObserveResponse resp;
    grpc::ClientContext ctx;
    grpc::Status s = stub->Observe(&ctx, no_id, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(s.error_message().find("request_id"), std::string::npos) << s.error_message();
  }
  expect(with({}), "observations: the batch is empty");
  auto good = Obs("cup", "pour", "from", 1.0);
  expect(with({good, Obs("cup", "pour", "from", 1.5)}), "observations[1].score");
  expect(with({good, Obs("cup", "pour", "from", std::nan(""))}), "observations[1].score");
  expect(with({Obs("", "pour", "from", 1)}), "observations[0].object");
  expect(with({Obs("cup", "pour\n", "from", 1)}), "observations[0].action");
  expect(with({Obs("cup", "pour", "from", 1, v1::SOURCE_UNSPECIFIED)}), "observations[0].source");
  auto heavy = good;
  heavy.set_weight(0);
  expect(with({heavy}), "observations[0].weight");
  std::vector<v1::Observation> many(101, good);
  expect(with(many), "limit of 100");
  auto p1 = good, p2 = good;
  p1.set_predicate("pourFrom");
  p2.set_predicate("pouredFrom");
  expect(with({p1, p2}), "observations[1].predicate");
  EXPECT_EQ(Count("SELECT count(*) FROM roar.observations"), 0);
  EXPECT_EQ(Count("SELECT count(*) FROM roar.objects"), 0) << "no partial write";
}

TEST_F(Knowledge, PredicatesAreDefinedByObservationsOrExplicitlyAndNeverContradicted) {
  v1::ObserveRequest req;
  req.set_request_id("p1");
  auto o = Obs("knife", "cut", "with", 1.0, v1::SOURCE_IMPORT);
  o.set_predicate("cutWith");
  *req.add_observations() = o;
  ROAR_ASSERT_OK(client_->Observe(req));
  // Another name for the same (action, role) in a later batch: refused whole.
  req.set_request_id("p2");
  req.mutable_observations(0)->set_predicate("slice");
  *req.add_observations() = Obs("cleaver", "cut", "with", 1.0);
  auto bad = client_->Observe(req);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("cutWith"), std::string::npos) << bad.status();
  EXPECT_EQ(Count("SELECT count(*) FROM roar.observations"), 1);
  // DefinePredicate renames; a name already used elsewhere is ALREADY_EXISTS.
  v1::DefinePredicateRequest def;
  def.mutable_predicate()->set_action("cut");
  def.mutable_predicate()->set_role("null");
  def.mutable_predicate()->set_name("cutObj");
  auto created = client_->DefinePredicate(def);
  ROAR_ASSERT_OK(created);
  EXPECT_TRUE(created->created());
  def.mutable_predicate()->set_name("cutWith");
  EXPECT_EQ(client_->DefinePredicate(def).status().code(), absl::StatusCode::kAlreadyExists);
  def.mutable_predicate()->set_name("cuttable");
  auto renamed = client_->DefinePredicate(def);
  ROAR_ASSERT_OK(renamed);
  EXPECT_FALSE(renamed->created());
  auto all = client_->AllPredicates();
  ROAR_ASSERT_OK(all);
  ASSERT_EQ(all->size(), 2u);
  EXPECT_EQ((*all)[0].name(), "cutWith");
  EXPECT_EQ((*all)[1].name(), "cuttable");
  // The read model follows the rename.
  ASSERT_TRUE(WaitFor([&] {
    v1::FindObjectsRequest fo;
    fo.add_predicates("cuttable");
    return client_->FindObjects(fo).ok();
  }));
}

TEST_F(Knowledge, FeaturesAreSetReplacedAndRead) {
  v1::SetFeaturesRequest set;
  set.set_object("banana");
  (*set.mutable_features())["length"] = 0.18;
  (*set.mutable_features())["edible"] = 1;
  auto r = client_->SetFeatures(set);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(r->features().size(), 2u);
  v1::SetFeaturesRequest replace;
  replace.set_object("banana");
  replace.set_replace(true);
  (*replace.mutable_features())["length"] = 0.2;
  r = client_->SetFeatures(replace);
  ROAR_ASSERT_OK(r);
  ASSERT_EQ(r->features().size(), 1u);
  EXPECT_DOUBLE_EQ(r->features().at("length"), 0.2);
  v1::GetFeaturesRequest get;
  get.add_objects("banana");
  get.add_objects("unicorn");
  auto g = client_->GetFeatures(get);
  ROAR_ASSERT_OK(g);
  ASSERT_EQ(g->objects_size(), 1);
  EXPECT_DOUBLE_EQ(g->objects(0).features().at("length"), 0.2);
  ASSERT_EQ(g->unknown_objects_size(), 1);
  (*set.mutable_features())["mass"] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(client_->SetFeatures(set).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(Knowledge, EntitiesAreListedInPages) {
  v1::ObserveRequest req;
  req.set_request_id("many");
  for (int i = 0; i < 25; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "obj%02d", i);
    *req.add_observations() = Obs(name, "lift", "null", 1);
  }
  ROAR_ASSERT_OK(client_->Observe(req));
  v1::ListEntitiesRequest list;
  list.set_kind(v1::ENTITY_KIND_OBJECT);
  list.set_page_size(10);
  std::vector<std::string> names;
  int pages = 0;
  do {
    auto page = client_->ListEntities(list);
    ROAR_ASSERT_OK(page);
    ++pages;
    names.insert(names.end(), page->names().begin(), page->names().end());
    list.set_page_token(page->next_page_token());
  } while (!list.page_token().empty());
  EXPECT_EQ(pages, 3);
  ASSERT_EQ(names.size(), 25u);
  EXPECT_EQ(names.front(), "obj00");
  EXPECT_EQ(names.back(), "obj24");
  list.set_page_token("");
  list.set_prefix("obj1");
  auto prefixed = client_->ListEntities(list);
  ROAR_ASSERT_OK(prefixed);
  EXPECT_EQ(prefixed->names_size(), 10);
  v1::ListEntitiesRequest roles;
  roles.set_kind(v1::ENTITY_KIND_ROLE);
  auto r = client_->ListEntities(roles);
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(r->names(0), "from");
  EXPECT_EQ(client_->ListEntities(v1::ListEntitiesRequest{}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(Knowledge, DeadlinesAreHonouredAndTheServerKeepsServing) {
  // An administrator holds a lock on the evidence log; a write that cannot get
  // it within its deadline fails DEADLINE_EXCEEDED and leaves nothing behind.
  pqxx::connection admin(db_);
  pqxx::work lock(admin);
  lock.exec("LOCK TABLE roar.observations IN ACCESS EXCLUSIVE MODE");
  Client hurried(ClientOptions{.address = server_->address(),
                               .deadline = std::chrono::milliseconds(300),
                               .max_attempts = 1});
  v1::ObserveRequest req;
  req.set_request_id("late");
  *req.add_observations() = Obs("cup", "pour", "from", 1.0);
  auto r = hurried.Observe(req);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDeadlineExceeded) << r.status();
  lock.abort();
  // After the lock is gone the same request id is stored (once).
  ROAR_ASSERT_OK(client_->Observe(req));
  EXPECT_EQ(Count("SELECT count(*) FROM roar.observations"), 1);
}

}  // namespace
}  // namespace roar::server
