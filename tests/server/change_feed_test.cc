// The live read model: changes made by anyone (psql included) are visible
// within a second through LISTEN/NOTIFY; an idle server sends PostgreSQL no
// queries; the server survives a PostgreSQL restart.
#include <pqxx/pqxx>
#include <iostream>
#include <thread>

#include "roar/client/client.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::FreshDatabase;
using roar::testing::Psql;
using roar::testing::TestThread;
using roar::testing::WaitFor;
using Clock = std::chrono::steady_clock;

bool Knows(Client& client, const std::string& object, const std::string& predicate) {
  auto r = client.GetAffordances(object);
  if (!r.ok()) return false;
  for (const auto& a : r->affordances()) {
    if (a.predicate() == predicate) return true;
  }
  return false;
}

constexpr const char* kInsertSpatula =
    "INSERT INTO roar.objects(name) VALUES ('spatula') ON CONFLICT DO NOTHING;"
    "INSERT INTO roar.actions(name) VALUES ('flip') ON CONFLICT DO NOTHING;"
    "INSERT INTO roar.predicates(action, role, name) VALUES ('flip', 'with', 'flipWith') "
    "  ON CONFLICT DO NOTHING;"
    "INSERT INTO roar.observations(object, action, role, score, source) "
    "  VALUES ('spatula', 'flip', 'with', 1, 'manual');";

TEST(ChangeFeed, APsqlInsertIsServedWithinOneSecond) {
  std::string db = FreshDatabase();
  auto server = roar::testing::StartServer(db);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  EXPECT_EQ(client.GetAffordances("spatula").status().code(), absl::StatusCode::kNotFound);
  auto started = Clock::now();
  auto psql = Psql(db, kInsertSpatula);
  ASSERT_EQ(psql.exit_code, 0) << psql.err;
  auto committed = Clock::now();
  // Visible without any call that would refresh the read model; how soon is
  // reported, not asserted (roar-bench-read-model measures it).
  ASSERT_TRUE(
      WaitFor([&] { return Knows(client, "spatula", "flipWith"); }, std::chrono::seconds(30)));
  auto seen = Clock::now();
  std::cout << "visible after "
            << std::chrono::duration_cast<std::chrono::milliseconds>(seen - committed).count()
            << " ms (psql itself took "
            << std::chrono::duration_cast<std::chrono::milliseconds>(committed - started).count()
            << " ms)\n";
}

// An object with no evidence (only features here) is served after a restart
// as it was before: known, with no affordances.
TEST(ChangeFeed, AnObjectWithoutEvidenceIsStillServedAfterARestart) {
  std::string db = FreshDatabase();
  {
    auto server = roar::testing::StartServer(db);  // migrates
    ASSERT_NE(server, nullptr);
    auto psql = Psql(db,
                     "INSERT INTO roar.objects(name) VALUES ('mug');"
                     "INSERT INTO roar.object_features(object, feature, value) "
                     "VALUES ('mug', 'mass', 0.3);");
    ASSERT_EQ(psql.exit_code, 0) << psql.err;
    Client client(ClientOptions{.address = server->address()});
    ASSERT_TRUE(WaitFor([&] { return client.GetAffordances("mug").ok(); }));
  }
  auto server = roar::testing::StartServer(db);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  auto r = client.GetAffordances("mug");
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(r->affordances_size(), 0) << r->DebugString();
}

TEST(ChangeFeed, KeepsUpWithConcurrentWriters) {
  // Notifications arriving while the feed runs its own queries are buffered
  // by libpq and leave the socket unreadable; none may be lost.
  std::string db = FreshDatabase();
  auto server = roar::testing::StartServer(db);
  ASSERT_NE(server, nullptr);
  std::vector<std::thread> writers;
  for (int w = 0; w < 4; ++w) {
    writers.emplace_back([&, w] {
      Client c(ClientOptions{.address = server->address()});
      for (int b = 0; b < 20; ++b) {
        v1::ObserveRequest req;
        for (int i = 0; i < 500; ++i) {
          auto* o = req.add_observations();
          o->set_object("o" + std::to_string(w) + "_" + std::to_string(b) + "_" +
                        std::to_string(i));
          o->set_action("lift");
          o->set_role("null");
          o->set_score(1);
          o->set_source(v1::SOURCE_MANUAL);
        }
        ASSERT_TRUE(c.Observe(req).ok());
      }
    });
  }
  for (auto& t : writers) t.join();
  Client client(ClientOptions{.address = server->address()});
  // Every object of every batch becomes visible.
  EXPECT_TRUE(WaitFor(
      [&] {
        for (int w = 0; w < 4; ++w) {
          for (int b = 0; b < 20; ++b) {
            if (!client.GetAffordances("o" + std::to_string(w) + "_" + std::to_string(b) + "_499")
                     .ok()) {
              return false;
            }
          }
        }
        return true;
      },
      std::chrono::seconds(5)));
}

bool Found(Client& client, const std::string& object) {
  return client.GetAffordances(object).ok();
}
bool Gone(Client& client, const std::string& object) {
  return client.GetAffordances(object).status().code() == absl::StatusCode::kNotFound;
}

// Every kind of change, by the API and by psql, is served (or gone) within
// the bound, without any call that would refresh the read model.
TEST(ChangeFeed, APIWritesAndPsqlInsertsDeletesAndTruncatesAreEachServed) {
  std::string db = FreshDatabase();
  auto server = roar::testing::StartServer(db);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  const auto bound = std::chrono::seconds(1);
  // A write through the API is served as soon as it is acknowledged.
  ROAR_ASSERT_OK(client.Observe(roar::testing::OneObservation("knife", "cut", "with")));
  EXPECT_TRUE(Found(client, "knife")) << "read-your-writes";
  // A write through psql.
  ASSERT_EQ(Psql(db, kInsertSpatula).exit_code, 0);
  EXPECT_TRUE(WaitFor([&] { return Knows(client, "spatula", "flipWith"); }, bound));
  // DELETE of some evidence: the fact goes, the object stays.
  ASSERT_EQ(Psql(db, "INSERT INTO roar.observations(object, action, role, score, source) "
                     "VALUES ('spatula', 'cut', 'with', 1, 'manual')")
                .exit_code,
            0);
  ASSERT_TRUE(WaitFor([&] { return client.GetAffordances("spatula")->affordances_size() == 2; },
                      bound));
  ASSERT_EQ(
      Psql(db, "DELETE FROM roar.observations WHERE object = 'spatula' AND action = 'cut'").exit_code,
      0);
  EXPECT_TRUE(WaitFor([&] { return client.GetAffordances("spatula")->affordances_size() == 1; },
                      bound));
  // DELETE of a whole object: NOT_FOUND afterwards.
  auto psql = Psql(db,
                   "BEGIN; DELETE FROM roar.observations WHERE object = 'spatula';"
                   "DELETE FROM roar.objects WHERE name = 'spatula'; COMMIT;");
  ASSERT_EQ(psql.exit_code, 0) << psql.err;
  EXPECT_TRUE(WaitFor([&] { return Gone(client, "spatula"); }, bound));
  EXPECT_TRUE(Found(client, "knife"));
  // TRUNCATE: everything is gone.
  psql = Psql(db, "TRUNCATE roar.observations, roar.requests, roar.objects CASCADE");
  ASSERT_EQ(psql.exit_code, 0) << psql.err;
  EXPECT_TRUE(WaitFor([&] { return Gone(client, "knife"); }, bound));
  // And the server goes on serving new writes.
  ROAR_ASSERT_OK(client.Observe(roar::testing::OneObservation("ladle", "stir", "with")));
  EXPECT_TRUE(Found(client, "ladle"));
}

// New evidence of one cell (a psql INSERT, the API) changes that cell and
// keeps the object's other facts; Watch announces the object with all of
// them.
TEST(ChangeFeed, NewEvidenceOfOneCellKeepsTheObjectsOtherFacts) {
  std::string db = FreshDatabase();
  auto server = roar::testing::StartServer(db);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  v1::ObserveRequest req;
  req.set_request_id("two-cells");
  for (const char* action : {"cut", "stir"}) {
    auto* o = req.add_observations();
    o->set_object("knife");
    o->set_action(action);
    o->set_role("with");
    o->set_score(1);
    o->set_source(v1::SOURCE_MANUAL);
  }
  ROAR_ASSERT_OK(client.Observe(req));
  auto score = [&](const std::string& action) {
    auto r = client.GetAffordances("knife");
    if (!r.ok()) return -1.0;
    for (const auto& a : r->affordances()) {
      if (a.action() == action) return a.score();
    }
    return -1.0;
  };
  ASSERT_DOUBLE_EQ(score("stir"), 1);
  // A row of the other cell that notifies nothing (its trigger off): a load
  // of the whole object would serve it, a load of the notified cell does not.
  auto silent =
      Psql(db,
           "BEGIN; ALTER TABLE roar.observations DISABLE TRIGGER observations_notify_insert;"
           "INSERT INTO roar.observations(object, action, role, score, source) "
           "VALUES ('knife', 'stir', 'with', 0.2, 'manual');"
           "ALTER TABLE roar.observations ENABLE TRIGGER observations_notify_insert; COMMIT;");
  ASSERT_EQ(silent.exit_code, 0) << silent.err;
  auto stream = client.Watch(v1::WatchAffordancesRequest{});
  v1::AffordanceChange hello;
  ASSERT_TRUE(stream->Next(&hello));
  ASSERT_EQ(Psql(db,
                 "INSERT INTO roar.observations(object, action, role, score, source) "
                 "VALUES ('knife', 'cut', 'with', 0.6, 'manual')")
                .exit_code,
            0);
  v1::AffordanceChange change;
  ASSERT_TRUE(stream->Next(&change));
  stream->Cancel();
  v1::AffordanceChange rest;
  while (stream->Next(&rest)) {
  }
  EXPECT_EQ(change.kind(), v1::CHANGE_KIND_FACTS);
  EXPECT_EQ(change.object(), "knife");
  ASSERT_EQ(change.affordances_size(), 2) << "the change carries the object's every fact";
  EXPECT_EQ(change.affordances(0).action(), "cut");
  EXPECT_DOUBLE_EQ(change.affordances(0).score(), 0.6);
  EXPECT_EQ(change.affordances(1).action(), "stir");
  EXPECT_DOUBLE_EQ(score("cut"), 0.6) << "served when announced";
  EXPECT_DOUBLE_EQ(score("stir"), 1) << "the other cell stays, and only the notified one is read";
  EXPECT_EQ(client.GetAffordances("knife")->affordances_size(), 2);
  // A cell new to the object, through the API: served when acknowledged.
  ROAR_ASSERT_OK(client.Observe(roar::testing::OneObservation("knife", "peel", "with")));
  EXPECT_EQ(client.GetAffordances("knife")->affordances_size(), 3) << "read-your-writes";
  EXPECT_DOUBLE_EQ(score("stir"), 1);
  EXPECT_DOUBLE_EQ(score("cut"), 0.6);
}

// An acknowledged Observe is served by the same server at once, also while
// another writer keeps the change feed busy.
TEST(ChangeFeed, ReadYourWritesUnderAConcurrentWriter) {
  std::string db = FreshDatabase();
  auto server = roar::testing::StartServer(db);
  ASSERT_NE(server, nullptr);
  std::atomic<bool> stop{false};
  std::atomic<int> background{0};
  TestThread other(
      [&] {
        Client c(ClientOptions{.address = server->address()});
        for (int b = 0; !stop && b < 10000; ++b) {
          v1::ObserveRequest req;
          for (int i = 0; i < 100; ++i) {
            auto* o = req.add_observations();
            o->set_object("bulk" + std::to_string(b % 50) + "_" + std::to_string(i));
            o->set_action("lift");
            o->set_role("null");
            o->set_score(0.5);
            o->set_source(v1::SOURCE_MANUAL);
          }
          if (c.Observe(req).ok()) ++background;
        }
      },
      [&] { stop = true; });
  Client client(ClientOptions{.address = server->address()});
  int misses = 0;
  for (int i = 0; i < 60; ++i) {
    const std::string object = "mine" + std::to_string(i);
    ROAR_ASSERT_OK(client.Observe(roar::testing::OneObservation(object, "cut", "with")));
    if (!Found(client, object)) ++misses;
    // A newer observation of the same cell is served too (not the old belief).
    v1::ObserveRequest req = roar::testing::OneObservation(object, "cut", "with");
    req.mutable_observations(0)->set_score(0);
    ROAR_ASSERT_OK(client.Observe(req));
    auto r = client.GetAffordances(object);
    if (!r.ok() || r->affordances_size() != 1 || r->affordances(0).score() != 0) ++misses;
  }
  other.Join();
  EXPECT_EQ(misses, 0) << "reads through the same server after an acknowledged write";
  EXPECT_GT(background.load(), 0) << "the other writer wrote meanwhile";
}

// WatchAffordances announces deletes: an object deleted in psql is REMOVED,
// once, in order after its facts.
TEST(ChangeFeed, WatchAnnouncesDeletedObjects) {
  std::string db = FreshDatabase();
  auto server = roar::testing::StartServer(db);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  auto stream = client.Watch(v1::WatchAffordancesRequest{});
  v1::AffordanceChange hello;
  ASSERT_TRUE(stream->Next(&hello));
  ROAR_ASSERT_OK(client.Observe(roar::testing::OneObservation("cup", "pour", "from")));
  ASSERT_EQ(Psql(db, "BEGIN; DELETE FROM roar.observations WHERE object = 'cup';"
                     "DELETE FROM roar.objects WHERE name = 'cup'; COMMIT;")
                .exit_code,
            0);
  std::vector<std::pair<int, std::string>> seen;
  v1::AffordanceChange change;
  uint64_t last = hello.revision();
  while (seen.size() < 2 && stream->Next(&change)) {
    EXPECT_EQ(change.revision(), last + 1) << "in order, each once";
    last = change.revision();
    seen.emplace_back(change.kind(), change.object());
  }
  stream->Cancel();
  while (stream->Next(&change)) {
  }
  EXPECT_EQ(seen, (std::vector<std::pair<int, std::string>>{{v1::CHANGE_KIND_FACTS, "cup"},
                                                             {v1::CHANGE_KIND_REMOVED, "cup"}}));
}

// query_start of every backend of the database but ours.
std::map<int, std::string> ServerBackends(pqxx::connection& c) {
  pqxx::work w(c);
  std::map<int, std::string> out;
  for (const auto& r : w.exec("SELECT pid, coalesce(query_start::text, '') FROM pg_stat_activity "
                              "WHERE datname = current_database() AND pid <> pg_backend_pid()")) {
    out[r[0].as<int>()] = r[1].as<std::string>();
  }
  w.commit();
  return out;
}

TEST(ChangeFeed, AnIdleServerSendsPostgresNoQueries) {
  std::string db = FreshDatabase();
  auto server = roar::testing::StartServer(db);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  // Some traffic first: a write (pool connection) and reads (none reach PG).
  v1::ObserveRequest req;
  auto* o = req.add_observations();
  o->set_object("cup");
  o->set_action("pour");
  o->set_role("from");
  o->set_score(1);
  o->set_source(v1::SOURCE_MANUAL);
  ROAR_ASSERT_OK(client.Observe(req));
  ASSERT_TRUE(WaitFor([&] { return client.GetAffordances("cup").ok(); }));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  pqxx::connection watcher(db);
  auto before = ServerBackends(watcher);
  ASSERT_GE(before.size(), 2u) << "the read model's LISTEN connection and a pool connection";
  // Reads are answered from memory: they add no query.
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(client.GetAffordances("cup").ok());
  std::this_thread::sleep_for(std::chrono::seconds(5));
  auto after = ServerBackends(watcher);
  EXPECT_EQ(before, after) << "query_start of the server's backends advanced while idle";
}

TEST(ChangeFeed, TheServerSurvivesAPostgresRestart) {
  // A cluster of this test alone, since it is stopped and started.
  roar::testing::TestCluster cluster;
  auto server = roar::testing::StartServer(cluster.conninfo());
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  ASSERT_EQ(Psql(cluster.conninfo(), kInsertSpatula).exit_code, 0);
  ASSERT_TRUE(WaitFor([&] { return Knows(client, "spatula", "flipWith"); }));

  std::atomic<bool> stop{false};
  std::atomic<int> reads{0}, failed_reads{0};
  TestThread reader(
      [&] {
        Client c(ClientOptions{.address = server->address(), .max_attempts = 1});
        while (!stop) {
          if (Knows(c, "spatula", "flipWith")) {
            ++reads;
          } else {
            ++failed_reads;
          }
        }
      },
      [&] { stop = true; });
  Client writer(ClientOptions{.address = server->address(),
                              .deadline = std::chrono::milliseconds(2000),
                              .max_attempts = 1});
  auto write = [&](const std::string& id) {
    v1::ObserveRequest req;
    req.set_request_id(id);
    auto* o = req.add_observations();
    o->set_object("spatula");
    o->set_action("flip");
    o->set_role("with");
    o->set_score(0.9);
    o->set_source(v1::SOURCE_EXECUTION);
    return writer.Observe(req).status();
  };
  ROAR_ASSERT_OK(write("before"));

  ROAR_ASSERT_OK(cluster.pg().Stop());
  EXPECT_EQ(write("during").code(), absl::StatusCode::kUnavailable);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ROAR_ASSERT_OK(cluster.pg().Restart());
  // Writes resume once the connection is back.
  ASSERT_TRUE(WaitFor([&] { return write("after").ok(); }, std::chrono::seconds(60)));
  // An insert made with psql after the restart becomes visible (once the
  // read model has reconnected) without any call that would refresh it.
  ASSERT_TRUE(WaitFor([&] { return server->read_model_connected(); }, std::chrono::seconds(60)));
  ASSERT_EQ(Psql(cluster.conninfo(),
                 "INSERT INTO roar.objects(name) VALUES ('whisk');"
                 "INSERT INTO roar.observations(object, action, role, score, source) "
                 "VALUES ('whisk', 'flip', 'with', 1, 'manual');")
                .exit_code,
            0);
  ASSERT_TRUE(WaitFor([&] { return Knows(client, "whisk", "flipWith"); }, std::chrono::seconds(30)));
  reader.Join();
  EXPECT_GT(reads, 0);
  EXPECT_EQ(failed_reads, 0) << "reads must never fail while PostgreSQL restarts";
  pqxx::connection c(cluster.conninfo());
  pqxx::work w(c);
  EXPECT_EQ(
      w.exec1("SELECT count(*) FROM roar.observations WHERE request_id IN ('before', 'after')")[0]
          .as<int>(),
      2);
  EXPECT_EQ(
      w.exec1("SELECT count(*) FROM roar.observations WHERE request_id = 'during'")[0].as<int>(),
      0);
}

}  // namespace
}  // namespace roar::server
