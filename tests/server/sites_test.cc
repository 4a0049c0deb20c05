// Knowledge sharing between sites on PostgreSQL logical replication: three
// embedded clusters and three servers on one machine; and two servers over
// one database.
#include <pqxx/pqxx>
#include <thread>

#include "roar/client/client.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::TestCluster;
using roar::testing::WaitFor;

// One site: its own cluster (TCP for its peers), server and client.
struct Site {
  explicit Site(const std::string& n)
      : name(n), cluster(std::make_unique<TestCluster>(/*tcp=*/true)) {
    Start();
  }
  void Start() {
    auto options = roar::testing::ServerOptionsFor(cluster->conninfo());
    options.site = name;
    options.replication_password = "secret-" + name;
    options.pg_log = cluster->pg().log_file();
    auto s = Server::Start(options);
    ASSERT_TRUE(s.ok()) << s.status();
    server = std::move(*s);
    client = std::make_unique<Client>(ClientOptions{.address = server->address()});
  }
  void Stop() {
    client.reset();
    server.reset();
  }
  std::string dsn() const {
    return "host=127.0.0.1 port=" + std::to_string(cluster->port()) +
           " dbname=roar user=roar_replication password=secret-" + name;
  }
  int64_t Count(const std::string& sql) {
    pqxx::connection c(cluster->conninfo());
    pqxx::work w(c);
    return w.exec1(sql)[0].as<int64_t>();
  }
  void Peer(Site& other) {
    v1::AddSiteRequest req;
    req.set_name(other.name);
    req.set_dsn(other.dsn());
    auto r = client->AddSite(req);
    ASSERT_TRUE(r.ok()) << name << " <- " << other.name << ": " << r.status();
  }
  // Observes one cell; returns the observation's id.
  int64_t Observe(const std::string& object, double score = 1.0,
                  const std::string& predicate = "") {
    v1::ObserveRequest req;
    auto* o = req.add_observations();
    o->set_object(object);
    o->set_action("stir");
    o->set_role("with");
    o->set_score(score);
    o->set_source(v1::SOURCE_EXECUTION);
    o->set_predicate(predicate);
    auto r = client->Observe(req);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? r->keys(0).id() : -1;
  }
  bool Serves(const std::string& object) { return client->GetAffordances(object).ok(); }
  v1::Site State(const std::string& peer) {
    auto r = client->ListSites();
    EXPECT_TRUE(r.ok()) << r.status();
    if (r.ok()) {
      for (const auto& s : r->sites()) {
        if (s.name() == peer) return s;
      }
    }
    return v1::Site{};
  }

  std::string name;
  std::unique_ptr<TestCluster> cluster;
  std::unique_ptr<Server> server;
  std::unique_ptr<Client> client;
};

void Mesh(std::vector<Site*> sites) {
  for (Site* a : sites) {
    for (Site* b : sites) {
      if (a != b) a->Peer(*b);
    }
  }
}

TEST(Sites, AnObservationAtOneSiteIsServedAtTheOthersOnceEach) {
  Site a("lab-a"), b("lab-b"), c("lab-c");
  Mesh({&a, &b, &c});
  int64_t id = a.Observe("whisk", 1.0, "stirWith");
  ASSERT_GT(id, 0);
  EXPECT_TRUE(
      WaitFor([&] { return b.Serves("whisk") && c.Serves("whisk"); }, std::chrono::seconds(5)));
  for (Site* s : {&b, &c}) {
    EXPECT_EQ(s->Count("SELECT count(*) FROM roar.observations WHERE site = 'lab-a' AND id = " +
                       std::to_string(id)),
              1)
        << s->name;
    // Nothing received is published again: no row comes back to its origin.
    EXPECT_EQ(s->Count("SELECT count(*) FROM roar.observations"), 1) << s->name;
  }
  EXPECT_EQ(a.Count("SELECT count(*) FROM roar.observations"), 1);
  // The peer's predicate definition arrives too, and the served fact names it.
  auto r = b.client->GetAffordances("whisk");
  ROAR_ASSERT_OK(r);
  ASSERT_EQ(r->affordances_size(), 1);
  EXPECT_TRUE(WaitFor([&] {
    auto again = b.client->GetAffordances("whisk");
    return again.ok() && again->affordances(0).predicate() == "stirWith";
  }));
  // The initial copy's table sync hands over to the streaming worker shortly after the copied
  // rows are visible; until then the subscription says "copying".
  EXPECT_TRUE(WaitFor([&] { return b.State("lab-a").state() == "replicating"; },
                      std::chrono::seconds(10)));
  auto list = b.client->ListSites();
  ROAR_ASSERT_OK(list);
  EXPECT_EQ(list->site(), "lab-b");
  ASSERT_EQ(list->sites_size(), 2);
  EXPECT_EQ(list->sites(0).name(), "lab-a");
  EXPECT_EQ(list->sites(0).state(), "replicating");
  EXPECT_NE(list->sites(0).dsn().find("password=***"), std::string::npos) << list->sites(0).dsn();
  EXPECT_GE(list->sites(0).lag_bytes(), 0);
}

TEST(Sites, AStoppedSiteCatchesUpWithoutLossOrDuplicates) {
  Site a("lab-a"), b("lab-b");
  Mesh({&a, &b});
  a.Observe("warmup");
  ASSERT_TRUE(WaitFor([&] { return b.Serves("warmup"); }, std::chrono::seconds(10)));
  b.Stop();
  ROAR_ASSERT_OK(b.cluster->pg().Stop());
  for (int batch = 0; batch < 20; ++batch) {
    v1::ObserveRequest req;
    for (int i = 0; i < 500; ++i) {
      auto* o = req.add_observations();
      o->set_object("o" + std::to_string(batch * 500 + i));
      o->set_action("lift");
      o->set_role("null");
      o->set_score(1);
      o->set_source(v1::SOURCE_IMPORT);
    }
    ROAR_ASSERT_OK(a.client->Observe(req));
  }
  ROAR_ASSERT_OK(b.cluster->pg().Restart());
  b.Start();
  EXPECT_TRUE(WaitFor(
      [&] {
        return b.Count("SELECT count(*) FROM roar.observations WHERE site = 'lab-a'") == 10001;
      },
      std::chrono::seconds(60)));
  EXPECT_EQ(b.Count("SELECT count(DISTINCT id) FROM roar.observations WHERE site = 'lab-a'"),
            10001);
  EXPECT_TRUE(WaitFor([&] { return b.Serves("o9999"); }));
}

TEST(Sites, APeerRowViolatingALocalConstraintDisablesOnlyThatSubscription) {
  Site a("lab-a"), b("lab-b"), c("lab-c");
  Mesh({&a, &b, &c});
  // Site B is stricter than its peers.
  pqxx::connection conn(b.cluster->conninfo());
  {
    pqxx::work w(conn);
    w.exec(
        "ALTER TABLE roar.observations ADD CONSTRAINT no_forbidden CHECK (object <> 'forbidden') "
        "NOT VALID");
    w.commit();
  }
  a.Observe("forbidden");
  EXPECT_TRUE(
      WaitFor([&] { return b.State("lab-a").state() == "disabled"; }, std::chrono::seconds(20)));
  v1::Site from_a = b.State("lab-a");
  EXPECT_FALSE(from_a.enabled());
  EXPECT_GE(from_a.apply_errors(), 1u);
  EXPECT_NE(from_a.last_error().find("no_forbidden"), std::string::npos) << from_a.last_error();
  // C took the row; B keeps receiving from C.
  EXPECT_TRUE(WaitFor([&] { return c.Serves("forbidden"); }, std::chrono::seconds(5)));
  c.Observe("from-c");
  EXPECT_TRUE(WaitFor([&] { return b.Serves("from-c"); }, std::chrono::seconds(5)));
  EXPECT_TRUE(WaitFor([&] { return b.State("lab-c").state() == "replicating"; },
                      std::chrono::seconds(10)))
      << b.State("lab-c").state();
  // The CLI reports the stopped subscription and its error.
  auto cli = roar::testing::RunCommand(
      {roar::testing::CliBinary(), "--server", b.server->address(), "sites", "list"});
  EXPECT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_NE(cli.out.find("lab-a  disabled"), std::string::npos) << cli.out;
  EXPECT_NE(cli.out.find("no_forbidden"), std::string::npos) << cli.out;
}

TEST(Sites, ARemovedSiteStopsReceivingAndCatchesUpWhenAddedAgain) {
  Site a("lab-a"), b("lab-b");
  b.Peer(a);
  a.Observe("first");
  ASSERT_TRUE(WaitFor([&] { return b.Serves("first"); }, std::chrono::seconds(10)));
  v1::RemoveSiteRequest rm;
  rm.set_name("lab-a");
  auto removed = b.client->RemoveSite(rm);
  ROAR_ASSERT_OK(removed);
  EXPECT_TRUE(removed->slot_dropped());
  a.Observe("second");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  EXPECT_FALSE(b.Serves("second")) << "a removed site receives nothing";
  EXPECT_EQ(b.client->RemoveSite(rm).status().code(), absl::StatusCode::kNotFound);
  b.Peer(a);
  EXPECT_TRUE(WaitFor([&] { return b.Serves("second"); }, std::chrono::seconds(10)));
  // The copy taken when re-adding skips what was already received.
  EXPECT_EQ(b.Count("SELECT count(*) FROM roar.observations WHERE site = 'lab-a'"), 2);
  // Re-added, the subscription finishes its copy and streams again.
  EXPECT_TRUE(WaitFor([&] { return b.State("lab-a").state() == "replicating"; },
                      std::chrono::seconds(10)))
      << b.State("lab-a").state();
  a.Observe("third");
  EXPECT_TRUE(WaitFor([&] { return b.Serves("third"); }, std::chrono::seconds(10)));
}

TEST(Sites, AddingAPeerChecksWhatItReaches) {
  Site a("lab-a"), b("lab-b");
  v1::AddSiteRequest req;
  req.set_name("lab-x");
  req.set_dsn(a.dsn());
  auto wrong = b.client->AddSite(req);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(wrong.status().message().find("belongs to site 'lab-a'"), std::string::npos)
      << wrong.status();
  req.set_name("lab-b");
  req.set_dsn(b.dsn());
  EXPECT_EQ(b.client->AddSite(req).status().code(), absl::StatusCode::kInvalidArgument);
  req.set_name("lab-a");
  req.set_dsn("host=127.0.0.1 port=" + std::to_string(roar::testing::FreePort()) +
              " dbname=roar user=roar_replication password=x");
  EXPECT_EQ(b.client->AddSite(req).status().code(), absl::StatusCode::kUnavailable);
  req.set_dsn("host=127.0.0.1 port=" + std::to_string(a.cluster->port()) +
              " dbname=roar user=roar_replication password=wrong");
  auto denied = b.client->AddSite(req);
  EXPECT_EQ(denied.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(denied.status().message().find("password authentication failed"), std::string::npos)
      << denied.status();
  EXPECT_EQ(denied.status().message().find("password=wrong"), std::string::npos) << "masked";
  b.Peer(a);
  req.set_dsn(a.dsn());
  EXPECT_EQ(b.client->AddSite(req).status().code(), absl::StatusCode::kAlreadyExists);
  // The replication role can read the publication and nothing it should not.
  pqxx::connection repl(a.dsn());
  pqxx::work w(repl);
  EXPECT_EQ(
      roar::testing::SqlStateOf([&] { w.exec("INSERT INTO roar.objects(name) VALUES ('x')"); }),
      "42501");
}

TEST(Sites, TwoServersOverOneDatabaseSeeEachOthersWritesWithinASecond) {
  std::string db = roar::testing::FreshDatabase();
  auto one = roar::testing::StartServer(db);
  auto two = roar::testing::StartServer(db);
  ASSERT_NE(one, nullptr);
  ASSERT_NE(two, nullptr);
  Client c1(ClientOptions{.address = one->address()});
  Client c2(ClientOptions{.address = two->address()});
  for (auto [writer, reader, object] :
       {std::tuple{&c1, &c2, "ladle"}, std::tuple{&c2, &c1, "tongs"}}) {
    v1::ObserveRequest req;
    auto* o = req.add_observations();
    o->set_object(object);
    o->set_action("stir");
    o->set_role("with");
    o->set_score(1);
    o->set_source(v1::SOURCE_MANUAL);
    auto started = std::chrono::steady_clock::now();
    ROAR_ASSERT_OK(writer->Observe(req));
    ASSERT_TRUE(
        WaitFor([&] { return reader->GetAffordances(object).ok(); }, std::chrono::seconds(3)));
    EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(1)) << object;
  }
}

}  // namespace
}  // namespace roar::server
