// Knowledge sharing between sites on PostgreSQL logical replication: three
// embedded clusters and three servers on one machine; and two servers over
// one database.
#include "db/sites.h"

#include <signal.h>

#include <atomic>
#include <fstream>
#include <iostream>
#include <mutex>
#include <pqxx/pqxx>
#include <set>
#include <thread>

#include "roar/client/client.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::RunCommand;
using roar::testing::TempDir;
using roar::testing::TestCluster;
using roar::testing::TestThread;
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
    options.metrics_listen = "127.0.0.1:0";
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
  // Whether the server's /metrics has the sample `line` ("name{labels} value").
  bool Metric(const std::string& line) {
    return ("\n" + roar::testing::HttpGet(server->metrics_port(), "/metrics"))
               .find("\n" + line + "\n") != std::string::npos;
  }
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

TEST(SubscriptionLog, TellsEachSubscriptionsLastErrorAndForgetsItAtAMark) {
  TempDir dir;
  const auto path = dir.path() / "postgres.log";
  auto append = [&](const std::string& text) { std::ofstream(path, std::ios::app) << text; };
  append(
      "2026-12-20 03:00:00.000 UTC [100] 00000 LOG:  logical replication apply worker for "
      "subscription \"roar_peer_a\" has started\n"
      "2026-12-20 03:00:00.100 UTC [100] 08006 ERROR:  could not receive data from WAL stream: "
      "server closed the connection unexpectedly\n"
      "2026-12-20 03:00:01.000 UTC [101] 00000 LOG:  logical replication table synchronization "
      "worker for subscription \"roar_peer_b\", table \"observations\" has started\n"
      "2026-12-20 03:00:01.100 UTC [101] 23514 ERROR:  new row violates check constraint \"c\"\n"
      "2026-12-20 03:00:01.200 UTC [101] 23514 CONTEXT:  COPY observations, line 1\n"
      "2026-12-20 03:00:01.300 UTC [999] 42P01 ERROR:  relation \"x\" does not exist\n"
      "2026-12-20 03:00:01.400 UTC [102] LOG:  logical replication apply worker for "
      "subscription \"roar_peer_c\" has started\n"
      "2026-12-20 03:00:01.500 UTC [102] ERROR:  a log without %e\n");
  SubscriptionLog log(path);
  auto errors = log.Errors();
  ASSERT_EQ(errors.size(), 3u);
  EXPECT_EQ(errors["roar_peer_a"].sqlstate, "08006");
  EXPECT_EQ(errors["roar_peer_a"].pid, "100");
  EXPECT_EQ(errors["roar_peer_b"].sqlstate, "23514");
  EXPECT_EQ(errors["roar_peer_b"].message, "new row violates check constraint \"c\"");
  EXPECT_EQ(errors["roar_peer_c"].sqlstate, "");
  EXPECT_EQ(errors["roar_peer_c"].message, "a log without %e");
  // A mark (roar.log_site_event) forgets what came before; a line being written is read once
  // it is whole.
  append(
      "2026-12-20 03:00:02.000 UTC [555] 00000 LOG:  roar: subscription \"roar_peer_b\" "
      "resumed\n2026-12-20 03:00:03.000 UTC [100] 53200 ERR");
  errors = log.Errors();
  EXPECT_EQ(errors.count("roar_peer_b"), 0u);
  EXPECT_EQ(errors["roar_peer_a"].sqlstate, "08006");
  append("OR:  out of memory\n");
  EXPECT_EQ(log.Errors()["roar_peer_a"].sqlstate, "53200");
}

TEST(SubscriptionLog, OnlyDataErrorsAreRowsThatCannotBeApplied) {
  for (const char* row : {"23505", "23514", "22P02", "42703", "P0001", "0A000"}) {
    EXPECT_TRUE(IsRowError(row)) << row;
  }
  // Connection, resources, object in use (a slot still held), shutdown, internal, unknown.
  for (const char* transient :
       {"08006", "08P01", "53100", "55006", "57P01", "58030", "XX000", "40001", ""}) {
    EXPECT_FALSE(IsRowError(transient)) << transient;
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
  EXPECT_TRUE(
      WaitFor([&] { return b.State("lab-a").state() == "replicating"; }, std::chrono::seconds(10)));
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

TEST(Sites, APeerRowThatCannotBeAppliedStopsOnlyItsSubscriptionVisiblyUntilResumed) {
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
      WaitFor([&] { return b.State("lab-a").state() == "stopped"; }, std::chrono::seconds(60)))
      << b.State("lab-a").state() << " " << b.State("lab-a").last_error();
  v1::Site from_a = b.State("lab-a");
  EXPECT_FALSE(from_a.enabled());
  EXPECT_GE(from_a.apply_errors(), 1u);
  EXPECT_NE(from_a.stop_error().find("23514"), std::string::npos) << from_a.stop_error();
  EXPECT_NE(from_a.stop_error().find("no_forbidden"), std::string::npos) << from_a.stop_error();
  EXPECT_EQ(from_a.resume_command(), "roar sites resume lab-a");
  EXPECT_EQ(from_a.resume_sql(), "ALTER SUBSCRIPTION \"roar_peer_lab-a\" ENABLE;");
  EXPECT_TRUE(b.Metric("roar_replication_stopped{peer=\"lab-a\"} 1"));
  EXPECT_TRUE(b.Metric("roar_replication_stopped{peer=\"lab-c\"} 0"));
  // Plain SQL says the same.
  EXPECT_EQ(b.Count("SELECT count(*) FROM roar.sites WHERE site = 'lab-a' AND NOT enabled AND "
                    "stop_sqlstate = '23514'"),
            1);
  // C took the row; B keeps receiving from C.
  EXPECT_TRUE(WaitFor([&] { return c.Serves("forbidden"); }, std::chrono::seconds(5)));
  c.Observe("from-c");
  EXPECT_TRUE(WaitFor([&] { return b.Serves("from-c"); }, std::chrono::seconds(10)));
  EXPECT_TRUE(
      WaitFor([&] { return b.State("lab-c").state() == "replicating"; }, std::chrono::seconds(10)))
      << b.State("lab-c").state();
  // The CLI reports the stopped subscription, its error and how to resume it.
  auto cli =
      RunCommand({roar::testing::CliBinary(), "--server", b.server->address(), "sites", "list"});
  EXPECT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_NE(cli.out.find("lab-a  stopped"), std::string::npos) << cli.out;
  EXPECT_NE(cli.out.find("no_forbidden"), std::string::npos) << cli.out;
  EXPECT_NE(cli.out.find("roar sites resume lab-a"), std::string::npos) << cli.out;
  // Stopped, it stays stopped: nothing re-enables it behind the operator's back.
  std::this_thread::sleep_for(std::chrono::seconds(3));
  EXPECT_EQ(b.State("lab-a").state(), "stopped");
  // The cause fixed, the subscription resumes and delivers the row; its error is gone.
  {
    pqxx::work w(conn);
    w.exec("ALTER TABLE roar.observations DROP CONSTRAINT no_forbidden");
    w.commit();
  }
  auto resumed = RunCommand(
      {roar::testing::CliBinary(), "--server", b.server->address(), "sites", "resume", "lab-a"});
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_TRUE(WaitFor([&] { return b.Serves("forbidden"); }, std::chrono::seconds(20)));
  EXPECT_TRUE(WaitFor(
      [&] {
        v1::Site s = b.State("lab-a");
        return s.state() == "replicating" && s.last_error().empty() && s.stop_error().empty();
      },
      std::chrono::seconds(20)))
      << b.State("lab-a").DebugString();
  EXPECT_EQ(b.Count("SELECT count(*) FROM roar.site_stops"), 0);
}

TEST(Sites, APeerStoppedOnARowIsResumedInPlainSql) {
  Site a("lab-a"), b("lab-b");
  b.Peer(a);
  pqxx::connection conn(b.cluster->conninfo());
  {
    pqxx::work w(conn);
    w.exec("ALTER TABLE roar.observations ADD CONSTRAINT no_bad CHECK (object <> 'bad') NOT VALID");
    w.commit();
  }
  a.Observe("bad");
  ASSERT_TRUE(
      WaitFor([&] { return b.State("lab-a").state() == "stopped"; }, std::chrono::seconds(60)));
  const std::string resume = b.State("lab-a").resume_sql();
  {
    pqxx::work w(conn);
    w.exec("ALTER TABLE roar.observations DROP CONSTRAINT no_bad");
    w.exec(resume);
    w.commit();
  }
  EXPECT_TRUE(WaitFor([&] { return b.Serves("bad"); }, std::chrono::seconds(20)));
  EXPECT_TRUE(WaitFor([&] { return b.Count("SELECT count(*) FROM roar.site_stops") == 0; },
                      std::chrono::seconds(10)));
  EXPECT_TRUE(
      WaitFor([&] { return b.State("lab-a").state() == "replicating"; }, std::chrono::seconds(20)));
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
  EXPECT_TRUE(
      WaitFor([&] { return b.State("lab-a").state() == "replicating"; }, std::chrono::seconds(10)))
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
  // A retry (the same name and DSN) finds the peer added; another DSN is refused.
  req.set_dsn(a.dsn());
  auto again = b.client->AddSite(req);
  ROAR_EXPECT_OK(again);
  if (again.ok()) {
    EXPECT_EQ(again->name(), "lab-a");
  }
  req.set_dsn(a.dsn() + " connect_timeout=3");
  EXPECT_EQ(b.client->AddSite(req).status().code(), absl::StatusCode::kAlreadyExists);
  // The replication role can read the publication and nothing it should not.
  pqxx::connection repl(a.dsn());
  pqxx::work w(repl);
  EXPECT_EQ(
      roar::testing::SqlStateOf([&] { w.exec("INSERT INTO roar.objects(name) VALUES ('x')"); }),
      "42501");
}

TEST(Sites, TheReplicationRoleReplicatesTheRoarDatabaseAndNothingElse) {
  Site a("lab-a");
  const std::string port = std::to_string(a.cluster->port());
  const std::string login =
      "host=127.0.0.1 port=" + port + " user=roar_replication password=secret-lab-a";
  // Logical replication of the roar database: what peers need.
  EXPECT_NO_THROW(pqxx::connection(login + " dbname=roar replication=database"));
  // No physical replication, so no base backup of the cluster.
  TempDir backup;
  auto basebackup = RunCommand({a.cluster->pg().bin_dir() + "/pg_basebackup", "-d", login, "-D",
                                (backup.path() / "copy").string(), "-w", "--no-sync"});
  EXPECT_NE(basebackup.exit_code, 0) << basebackup.out;
  EXPECT_NE(basebackup.err.find("pg_hba.conf rejects replication connection"), std::string::npos)
      << basebackup.err;
  EXPECT_FALSE(std::filesystem::exists(backup.path() / "copy" / "PG_VERSION"));
  // No other database.
  for (const char* db : {"postgres", "template1"}) {
    EXPECT_THROW(pqxx::connection(login + " dbname=" + db), pqxx::broken_connection) << db;
  }
  // In the roar database: the published tables, not the tokens (nor any write).
  pqxx::connection repl(login + " dbname=roar");
  {
    pqxx::work w(repl);
    EXPECT_NO_THROW(w.exec("SELECT count(*) FROM roar.observations, roar.predicates"));
  }
  EXPECT_EQ(roar::testing::SqlStateOf([&] {
              pqxx::work w(repl);
              w.exec("SELECT hash FROM roar.tokens");
            }),
            "42501");
  EXPECT_EQ(roar::testing::SqlStateOf([&] {
              pqxx::work w(repl);
              w.exec("SELECT * FROM roar.site_stops");
            }),
            "42501");
}

TEST(Sites, AWrongPasswordIsNamedAsAnAuthenticationFailure) {
  Site a("lab-a"), b("lab-b");
  b.Peer(a);
  ASSERT_TRUE(
      WaitFor([&] { return b.State("lab-a").state() == "replicating"; }, std::chrono::seconds(20)));
  // The peer's password changes under the subscription.
  {
    pqxx::connection c(a.cluster->conninfo());
    pqxx::work w(c);
    w.exec("ALTER ROLE roar_replication PASSWORD 'changed'");
    w.exec(
        "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE usename = "
        "'roar_replication'");
    w.commit();
  }
  EXPECT_TRUE(WaitFor([&] { return b.State("lab-a").state() == "authentication-failed"; },
                      std::chrono::seconds(30)))
      << b.State("lab-a").DebugString();
  EXPECT_NE(b.State("lab-a").last_error().find("password authentication failed"), std::string::npos)
      << b.State("lab-a").last_error();
  // Fixed, it replicates again by itself and the error is gone.
  {
    pqxx::connection c(a.cluster->conninfo());
    pqxx::work w(c);
    w.exec("ALTER ROLE roar_replication PASSWORD 'secret-lab-a'");
    w.commit();
  }
  a.Observe("after-fix");
  EXPECT_TRUE(WaitFor([&] { return b.Serves("after-fix"); }, std::chrono::seconds(30)));
  EXPECT_TRUE(WaitFor(
      [&] {
        v1::Site s = b.State("lab-a");
        return s.state() == "replicating" && s.last_error().empty();
      },
      std::chrono::seconds(20)))
      << b.State("lab-a").DebugString();
}

TEST(Sites, ASiteHeldByAPeerButNotSubscribedIsAWarning) {
  Site a("lab-a"), b("lab-b"), c("lab-c");
  // A chain, not a mesh: B receives from C, A only from B.
  b.Peer(c);
  a.Peer(b);
  c.Observe("from-c");
  ASSERT_TRUE(WaitFor([&] { return b.Serves("from-c"); }, std::chrono::seconds(10)));
  auto list = a.client->ListSites();
  ROAR_ASSERT_OK(list);
  ASSERT_EQ(list->warnings_size(), 1);
  EXPECT_NE(list->warnings(0).find("site lab-c"), std::string::npos) << list->warnings(0);
  EXPECT_NE(list->warnings(0).find("not transitive"), std::string::npos) << list->warnings(0);
  a.Peer(c);
  list = a.client->ListSites();
  ROAR_ASSERT_OK(list);
  EXPECT_EQ(list->warnings_size(), 0);
}

TEST(Sites, ConcurrentDefinitionsOfAPredicateKeepReplicatingAndAreReported) {
  Site a("lab-a"), b("lab-b");
  Mesh({&a, &b});
  // B defines pour-into in a transaction that stays open while A's definition arrives.
  pqxx::connection bconn(b.cluster->conninfo());
  auto local = std::make_unique<pqxx::work>(bconn);
  local->exec("INSERT INTO roar.actions (name) VALUES ('pour') ON CONFLICT DO NOTHING");
  local->exec("INSERT INTO roar.roles (name) VALUES ('into') ON CONFLICT DO NOTHING");
  local->exec("INSERT INTO roar.predicates (action, role, name) VALUES ('pour', 'into', 'pourIn')");
  v1::DefinePredicateRequest define;
  define.mutable_predicate()->set_action("pour");
  define.mutable_predicate()->set_role("into");
  define.mutable_predicate()->set_name("pourInto");
  ROAR_ASSERT_OK(a.client->DefinePredicate(define));
  // B's apply worker waits for the open transaction.
  EXPECT_TRUE(WaitFor(
      [&] {
        return b.Count(
                   "SELECT count(*) FROM pg_stat_activity WHERE backend_type = 'logical "
                   "replication worker' AND wait_event_type = 'Lock'") > 0;
      },
      std::chrono::seconds(20)));
  local->commit();
  local.reset();
  // Replication goes on both ways.
  a.Observe("jug");
  b.Observe("kettle");
  EXPECT_TRUE(
      WaitFor([&] { return b.Serves("jug") && a.Serves("kettle"); }, std::chrono::seconds(20)));
  for (Site* s : {&a, &b}) {
    v1::Site peer = s->State(s == &a ? "lab-b" : "lab-a");
    EXPECT_EQ(peer.state(), "replicating") << s->name << ": " << peer.DebugString();
    EXPECT_EQ(peer.apply_errors(), 0u) << s->name;
  }
  // Each site keeps the definition it held first and reports the other one.
  EXPECT_TRUE(WaitFor([&] {
    auto l = b.client->ListSites();
    return l.ok() && l->conflicts_size() == 1;
  }));
  auto at_b = b.client->ListSites();
  ROAR_ASSERT_OK(at_b);
  ASSERT_EQ(at_b->conflicts_size(), 1);
  EXPECT_EQ(at_b->conflicts(0).held(), "pourIn (pour, into) of site lab-b");
  EXPECT_EQ(at_b->conflicts(0).offered(), "pourInto (pour, into) of site lab-a");
  EXPECT_TRUE(b.Metric("roar_predicate_conflicts 1"));
  bool warned = false;
  for (const auto& w : at_b->warnings())
    warned |= w.find("predicate conflict") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_TRUE(WaitFor([&] {
    auto l = a.client->ListSites();
    return l.ok() && l->conflicts_size() == 1 &&
           l->conflicts(0).offered() == "pourIn (pour, into) of site lab-b";
  }));
  // Resolved by one definition at both sites: B takes A's, and neither reports it any more.
  ROAR_ASSERT_OK(b.client->DefinePredicate(define));
  EXPECT_TRUE(WaitFor(
      [&] {
        auto la = a.client->ListSites();
        auto lb = b.client->ListSites();
        return la.ok() && lb.ok() && la->conflicts_size() == 0 && lb->conflicts_size() == 0;
      },
      std::chrono::seconds(10)));
  EXPECT_TRUE(b.Metric("roar_predicate_conflicts 0"));
}

// One site as an operator runs it: a roar-server process with its embedded
// cluster in a data directory, on a fixed PostgreSQL port for its peers.
struct SiteProcess {
  explicit SiteProcess(const std::string& n)
      : name(n), pg_port(roar::testing::FreePort()), dir(std::make_unique<TempDir>("roar-site")) {
    Prepare();
    Start();
  }
  // Stops roar-server and waits for its cluster, which would otherwise still
  // write into the directory being removed.
  ~SiteProcess() {
    if (proc) Stop(SIGTERM);
  }
  // A data directory copied from the tests' initialised cluster (no initdb).
  void Prepare() {
    auto copied =
        RunCommand({"/bin/cp", "-a", roar::testing::ClusterTemplate().string(), data().string()});
    ASSERT_EQ(copied.exit_code, 0) << copied.err;
    std::ofstream(dir->path() / "replication-password") << "secret-" << name << "\n";
  }
  std::filesystem::path data() const { return dir->path() / "data"; }
  void Start() {
    proc = std::make_unique<roar::testing::ServerProcess>(std::vector<std::string>{
        "--site", name, "--data-dir", data().string(), "--pg-port", std::to_string(pg_port),
        "--replication-password-file", (dir->path() / "replication-password").string(),
        "--learners", "off"});
    std::lock_guard lock(mu);
    address = proc->address();
  }
  // SIGTERM (a clean stop) or SIGKILL (the embedded cluster then stops by
  // itself, as when roar-server crashes).
  void Stop(int signal) {
    std::ifstream lock(data() / "postmaster.pid");
    pid_t postmaster = 0;
    lock >> postmaster;
    proc->process().Signal(signal);
    auto code = proc->process().Wait(std::chrono::seconds(120));
    ASSERT_TRUE(code.has_value()) << name << " did not exit";
    proc.reset();
    // Its cluster stops by itself when roar-server is killed; as a service
    // manager would, wait for that before starting again.
    auto gone = [postmaster] {
      if (postmaster <= 0 || ::kill(postmaster, 0) != 0) return true;
      std::ifstream stat("/proc/" + std::to_string(postmaster) + "/stat");
      std::string pid, comm, state;
      stat >> pid >> comm >> state;
      return state == "Z";
    };
    ASSERT_TRUE(WaitFor(gone, std::chrono::seconds(120))) << name << "'s postmaster";
  }
  std::string Address() {
    std::lock_guard lock(mu);
    return address;
  }
  // The end of roar-server's log, for failure messages.
  std::string LogTail() {
    if (!proc) return "";
    std::string err = proc->process().Stderr();
    return err.size() > 6000 ? err.substr(err.size() - 6000) : err;
  }
  std::unique_ptr<Client> NewClient(std::chrono::milliseconds deadline = std::chrono::seconds(5)) {
    return std::make_unique<Client>(
        ClientOptions{.address = Address(), .deadline = deadline, .max_attempts = 1});
  }
  std::string dsn() const {
    return "host=127.0.0.1 port=" + std::to_string(pg_port) +
           " dbname=roar user=roar_replication password=secret-" + name;
  }
  // Rows of `origin` held here: their count and their distinct ids.
  std::pair<int64_t, int64_t> Rows(const std::string& origin) {
    pqxx::connection c(dsn());
    pqxx::work w(c);
    pqxx::row r = w.exec_params1(
        "SELECT count(*), count(DISTINCT id) FROM roar.observations WHERE site = $1", origin);
    return {r[0].as<int64_t>(), r[1].as<int64_t>()};
  }
  // Subscribes to `peer`.
  void Peer(SiteProcess& peer) {
    v1::AddSiteRequest req;
    req.set_name(peer.name);
    req.set_dsn(peer.dsn());
    auto added = NewClient(std::chrono::seconds(60))->AddSite(req);
    ASSERT_TRUE(added.ok()) << name << " <- " << peer.name << ": " << added.status();
  }
  // Observes objects PREFIX0..PREFIX(n-1).
  void Observe(const std::string& prefix, int n) {
    v1::ObserveRequest req;
    for (int i = 0; i < n; ++i) {
      auto* o = req.add_observations();
      o->set_object(prefix + std::to_string(i));
      o->set_action("lift");
      o->set_role("null");
      o->set_score(1);
      o->set_source(v1::SOURCE_EXECUTION);
    }
    ROAR_ASSERT_OK(NewClient(std::chrono::seconds(30))->Observe(req));
  }
  // The state of every subscription ("" if the server does not answer).
  std::map<std::string, std::string> States() {
    std::map<std::string, std::string> out;
    auto r = NewClient(std::chrono::seconds(20))->ListSites();
    if (!r.ok()) return out;
    for (const auto& s : r->sites()) out[s.name()] = s.state();
    return out;
  }

  std::string name;
  int pg_port;
  std::unique_ptr<TempDir> dir;
  std::unique_ptr<roar::testing::ServerProcess> proc;
  std::mutex mu;
  std::string address;
};

TEST(Sites, EverySubscriptionResumesByItselfAfterEachSiteRestartsOrCrashesWhileAllWrite) {
  std::vector<std::unique_ptr<SiteProcess>> sites;
  for (const char* n : {"lab-a", "lab-b", "lab-c"}) {
    sites.push_back(std::make_unique<SiteProcess>(n));
    ASSERT_NE(sites.back()->proc->port(), 0);
  }
  for (auto& s : sites) {
    for (auto& peer : sites) {
      if (s != peer) {
        ASSERT_NO_FATAL_FAILURE(s->Peer(*peer));
      }
    }
  }
  auto all_replicating = [&] {
    for (auto& s : sites) {
      auto states = s->States();
      if (states.size() != 2) return false;
      for (const auto& [peer, state] : states) {
        if (state != "replicating") return false;
      }
    }
    return true;
  };
  ASSERT_TRUE(WaitFor(all_replicating, std::chrono::seconds(60)));

  // Every site writes all along; a write that fails while its site is down is
  // sent again (same request id) until it is acknowledged.
  std::atomic<bool> stop{false};
  std::vector<std::unique_ptr<TestThread>> writers;
  std::vector<int64_t> acknowledged(sites.size(), 0);
  for (size_t i = 0; i < sites.size(); ++i) {
    writers.push_back(std::make_unique<TestThread>(
        [&, i] {
          SiteProcess& site = *sites[i];
          for (int n = 0; !stop; ++n) {
            v1::ObserveRequest req;
            req.set_request_id(site.name + "-" + std::to_string(n));
            auto* o = req.add_observations();
            o->set_object("w-" + site.name + "-" + std::to_string(n));
            o->set_action("lift");
            o->set_role("null");
            o->set_score(1);
            o->set_source(v1::SOURCE_EXECUTION);
            while (!stop) {
              if (site.NewClient()->Observe(req).ok()) {
                ++acknowledged[i];
                break;
              }
              std::this_thread::sleep_for(std::chrono::milliseconds(100));
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
          }
        },
        [&] { stop = true; }));
  }
  for (auto& s : sites) {
    for (int signal : {SIGTERM, SIGKILL}) {
      std::this_thread::sleep_for(std::chrono::seconds(2));
      ASSERT_NO_FATAL_FAILURE(s->Stop(signal));
      std::this_thread::sleep_for(std::chrono::seconds(2));  // peers notice it is gone
      s->Start();
      ASSERT_NE(s->proc->port(), 0);
      const auto restarted = std::chrono::steady_clock::now();
      EXPECT_TRUE(WaitFor(all_replicating, std::chrono::seconds(120)))
          << s->name << " after signal " << signal;
      // Reported, not asserted (tests never assert timings).
      std::cout
          << "[ measure  ] every subscription replicating "
          << std::chrono::duration<double>(std::chrono::steady_clock::now() - restarted).count()
          << " s after " << s->name << " restarted (signal " << signal << ")\n";
    }
  }
  for (auto& w : writers) w->Join();
  for (size_t i = 0; i < sites.size(); ++i) EXPECT_GT(acknowledged[i], 0) << sites[i]->name;
  // Every site holds every row of every site exactly once.
  for (auto& origin : sites) {
    const auto [own, own_distinct] = origin->Rows(origin->name);
    EXPECT_EQ(own, own_distinct) << origin->name;
    EXPECT_GE(own, acknowledged[&origin - &sites[0]]) << origin->name;
    for (auto& s : sites) {
      if (s == origin) continue;
      EXPECT_TRUE(WaitFor(
          [&] {
            return s->Rows(origin->name) == std::pair{own, own};
          },
          std::chrono::seconds(120)))
          << s->name << " holds " << s->Rows(origin->name).first << " rows of " << origin->name
          << " (" << s->Rows(origin->name).second << " distinct), which holds " << own;
    }
  }
  EXPECT_TRUE(all_replicating());
}

TEST(Sites, ASiteRebuiltUnderItsNameIsTakenUpByItsPeersWithNothingDropped) {
  SiteProcess a("lab-a"), b("lab-b");
  ASSERT_NO_FATAL_FAILURE(a.Peer(b));
  ASSERT_NO_FATAL_FAILURE(b.Peer(a));
  ASSERT_NO_FATAL_FAILURE(a.Observe("old-", 20));
  ASSERT_TRUE(WaitFor(
      [&] {
        return b.Rows("lab-a") == std::pair<int64_t, int64_t>{20, 20};
      },
      std::chrono::seconds(30)));
  // Site A loses its data directory and starts again under its name.
  ASSERT_NO_FATAL_FAILURE(a.Stop(SIGTERM));
  std::filesystem::remove_all(a.data());
  ASSERT_NO_FATAL_FAILURE(a.Prepare());
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // a later incarnation second
  a.Start();
  ASSERT_NE(a.proc->port(), 0);
  EXPECT_EQ(a.Rows("lab-a").first, 0);
  // It writes at once, before it subscribes to anyone again.
  ASSERT_NO_FATAL_FAILURE(a.Observe("new-", 20));
  // B subscribes to the new incarnation by itself and takes every new row: no id of the new
  // incarnation is one B already held.
  EXPECT_TRUE(WaitFor(
      [&] {
        return b.Rows("lab-a") == std::pair<int64_t, int64_t>{40, 40};
      },
      std::chrono::seconds(120)))
      << b.Rows("lab-a").first << " rows of lab-a at lab-b; lab-b's log:\n"
      << b.LogTail();
  EXPECT_TRUE(
      WaitFor([&] { return b.States()["lab-a"] == "replicating"; }, std::chrono::seconds(60)))
      << b.States()["lab-a"];
  // A subscribes to B again and replication runs both ways.
  ASSERT_NO_FATAL_FAILURE(a.Peer(b));
  ASSERT_NO_FATAL_FAILURE(b.Observe("from-b-", 5));
  EXPECT_TRUE(WaitFor(
      [&] {
        return a.Rows("lab-b") == std::pair<int64_t, int64_t>{5, 5};
      },
      std::chrono::seconds(60)));
  ASSERT_NO_FATAL_FAILURE(a.Observe("newer-", 5));
  EXPECT_TRUE(WaitFor(
      [&] {
        return b.Rows("lab-a") == std::pair<int64_t, int64_t>{45, 45};
      },
      std::chrono::seconds(60)));
}

TEST(Sites, TwoServersOverOneDatabaseSeeEachOthersWrites) {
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
        WaitFor([&] { return reader->GetAffordances(object).ok(); }, std::chrono::seconds(60)));
    // Measured, not asserted (tests assert no timings): bench/RESULTS.md has the lag.
    std::cout << "[ measure ] " << object << " served at the other site after "
              << std::chrono::duration_cast<std::chrono::milliseconds>(
                     std::chrono::steady_clock::now() - started)
                     .count()
              << " ms\n";
  }
}

}  // namespace
}  // namespace roar::server
