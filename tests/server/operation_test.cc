// Tests of running roar-server in production: its configuration file and
// --check-config, draining on SIGTERM, and kill -9 in the middle of Observe
// batches. Real processes, real embedded PostgreSQL, real gRPC on loopback.
#include <signal.h>

#include <atomic>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <thread>

#include "roar/client/client.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::RunCommand;
using roar::testing::ServerBinary;
using roar::testing::ServerProcess;
using roar::testing::SourcePath;
using roar::testing::TempDir;
using roar::testing::TestThread;

std::set<std::string> ConfigKeys(const std::string& text) {
  std::set<std::string> keys;
  std::regex line("^([a-z0-9-]+) =", std::regex::multiline);
  for (std::sregex_iterator it(text.begin(), text.end(), line), end; it != end; ++it) {
    keys.insert((*it)[1]);
  }
  return keys;
}

TEST(ServerConfig, TheShippedFileListsEveryOptionAndIsValid) {
  std::string shipped = SourcePath("server/roar-server.conf");
  std::ifstream in(shipped);
  ASSERT_TRUE(in) << shipped;
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto printed = RunCommand({ServerBinary(), "--print-config"});
  ASSERT_EQ(printed.exit_code, 0) << printed.err;
  EXPECT_EQ(ConfigKeys(text), ConfigKeys(printed.out))
      << "server/roar-server.conf must document every option: regenerate it with "
         "roar-server --print-config";
  EXPECT_GE(ConfigKeys(text).size(), 10u);

  auto check = RunCommand({ServerBinary(), "--check-config", "--config", shipped});
  EXPECT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(check.err.find("configuration is valid"), std::string::npos) << check.err;
}

TEST(ServerConfig, CheckConfigNamesWhatIsWrong) {
  TempDir dir;
  std::string file = (dir.path() / "roar.conf").string();
  std::ofstream(file) << "# site A\nsite = lab-a\nlisen = 0.0.0.0:1\n";
  auto typo = RunCommand({ServerBinary(), "--check-config", "--config", file});
  EXPECT_EQ(typo.exit_code, 2);
  EXPECT_NE(typo.err.find(file + ":3: unknown option 'lisen'"), std::string::npos) << typo.err;

  std::ofstream(file) << "site = lab-a\nlisten = nowhere\n";
  auto bad = RunCommand({ServerBinary(), "--check-config", "--config", file});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--listen: expected HOST:PORT"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find(file), std::string::npos) << bad.err;

  // A flag fixes the file's mistake: flags override the file.
  auto fixed =
      RunCommand({ServerBinary(), "--config", file, "--listen", "0.0.0.0:7700", "--check-config"});
  EXPECT_EQ(fixed.exit_code, 0) << fixed.err;
  EXPECT_NE(fixed.out.find("\nlisten = 0.0.0.0:7700\n"), std::string::npos) << fixed.out;
  EXPECT_NE(fixed.out.find("\nsite = lab-a\n"), std::string::npos) << fixed.out;

  auto missing = RunCommand({ServerBinary(), "--config", (dir.path() / "none.conf").string()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("cannot read configuration file"), std::string::npos) << missing.err;
}

TEST(ServerConfig, TheServerRunsWithItsFileAndFlagsOverrideIt) {
  TempDir dir;
  std::string file = (dir.path() / "roar.conf").string();
  std::ofstream(file) << "site = lab-file\ndata-dir = " << (dir.path() / "data").string()
                      << "\ndrain-seconds = 3\n";
  {
    ServerProcess server({"--config", file});
    ASSERT_GT(server.port(), 0);
    EXPECT_NE(server.process().Stderr().find("site=lab-file"), std::string::npos);
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "data" / "PG_VERSION"));
  }
  ServerProcess server({"--config", file, "--data-dir", (dir.path() / "other").string()});
  ASSERT_GT(server.port(), 0);
  EXPECT_NE(server.process().Stderr().find("site=lab-file"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "other" / "PG_VERSION"))
      << "the flag overrides the file's data-dir";
}

// Observations of batch `b`: `per_batch` objects of their own.
v1::ObserveRequest Batch(int b, int per_batch) {
  v1::ObserveRequest req;
  req.set_request_id("batch-" + std::to_string(b));
  for (int j = 0; j < per_batch; ++j) {
    auto* o = req.add_observations();
    o->set_object("b" + std::to_string(b) + "o" + std::to_string(j));
    o->set_action("stir");
    o->set_role("with");
    o->set_score(1);
    o->set_source(v1::SOURCE_EXECUTION);
  }
  return req;
}

// Writes batches from two clients until told to stop or the server fails;
// records which batches were acknowledged.
struct Writers {
  std::atomic<bool> stop{false};
  std::atomic<int> next{0};
  std::mutex mu;
  std::set<int> acked;
  std::map<absl::StatusCode, int> failures;
  std::vector<std::thread> threads;
  // `keep_going`: write on after a failure (else stop at the first).
  Writers(const std::string& address, int per_batch, bool keep_going = false) {
    for (int t = 0; t < 2; ++t) {
      threads.emplace_back([this, address, per_batch, keep_going] {
        Client client(ClientOptions{.address = address,
                                    .deadline = std::chrono::seconds(20),
                                    .max_attempts = 1});
        while (!stop) {
          int b = next++;
          auto r = client.Observe(Batch(b, per_batch));
          std::lock_guard lock(mu);
          if (r.ok()) {
            acked.insert(b);
          } else {
            ++failures[r.status().code()];
            if (!keep_going) break;  // the server went away
          }
        }
      });
    }
  }
  size_t Acked() {
    std::lock_guard lock(mu);
    return acked.size();
  }
  void Join() {
    stop = true;
    for (auto& t : threads) {
      if (t.joinable()) t.join();
    }
  }
  // Also when a failed ASSERT leaves the test early.
  ~Writers() { Join(); }
};

// For each batch started, how many of its observations the server holds.
std::vector<int> StoredPerBatch(const std::string& address, int batches, int per_batch) {
  Client client(ClientOptions{.address = address});
  std::vector<int> stored(batches, 0);
  for (int b = 0; b < batches; ++b) {
    v1::ScoreRelationsRequest req;
    for (int j = 0; j < per_batch; ++j) {
      auto* c = req.add_cells();
      c->set_object("b" + std::to_string(b) + "o" + std::to_string(j));
      c->set_action("stir");
      c->set_role("with");
    }
    auto r = client.ScoreRelations(req);
    EXPECT_TRUE(r.ok()) << r.status();
    if (!r.ok()) continue;
    for (const auto& s : r->scores()) stored[b] += s.provenance() == v1::PROVENANCE_KNOWN;
  }
  return stored;
}

pid_t PostgresPid(const std::string& log) {
  std::smatch m;
  if (!std::regex_search(log, m, std::regex("event=embedded_postgres_started.* pid=([0-9]+)"))) {
    return 0;
  }
  return std::stoi(m[1]);
}

// SIGTERM while batches are in flight: the server drains them, exits 0, and
// after a restart holds every acknowledged batch whole.
TEST(ServerOperation, SigtermDrainsCallsInFlightAndLosesNothing) {
  constexpr int kPerBatch = 500;
  TempDir dir;
  std::string data = (dir.path() / "data").string();
  int started = 0;
  std::set<int> acked;
  {
    ServerProcess server({"--data-dir", data, "--drain-seconds", "20"});
    ASSERT_GT(server.port(), 0);
    Writers writers(server.address(), kPerBatch);
    ASSERT_TRUE(roar::testing::WaitFor([&] { return writers.Acked() >= 4; },
                                       std::chrono::seconds(60)));
    server.process().Signal(SIGTERM);
    auto code = server.process().Wait(std::chrono::seconds(60));
    writers.Join();
    ASSERT_TRUE(code.has_value()) << "roar-server did not stop";
    EXPECT_EQ(*code, 0) << server.process().Stderr();
    EXPECT_NE(server.process().Stderr().find("event=server_stopped"), std::string::npos);
    started = writers.next;
    acked = writers.acked;
  }
  ServerProcess again({"--data-dir", data});
  ASSERT_GT(again.port(), 0);
  auto stored = StoredPerBatch(again.address(), started, kPerBatch);
  for (int b = 0; b < started; ++b) {
    if (acked.count(b)) {
      EXPECT_EQ(stored[b], kPerBatch) << "acknowledged batch " << b << " is not whole";
    } else {
      EXPECT_TRUE(stored[b] == 0 || stored[b] == kPerBatch)
          << "batch " << b << " is half-written: " << stored[b];
    }
  }
}

// kill -9 in the middle of Observe batches: after a restart every
// acknowledged observation is there, and no batch is half-written.
TEST(ServerOperation, KillNineMidBatchLosesNoAcknowledgedObservation) {
  constexpr int kPerBatch = 500;
  TempDir dir;
  std::string data = (dir.path() / "data").string();
  int started = 0;
  std::set<int> acked;
  {
    ServerProcess server({"--data-dir", data});
    ASSERT_GT(server.port(), 0);
    pid_t pg = PostgresPid(server.process().Stderr());
    ASSERT_GT(pg, 0);
    Writers writers(server.address(), kPerBatch);
    ASSERT_TRUE(roar::testing::WaitFor([&] { return writers.Acked() >= 6; },
                                       std::chrono::seconds(60)));
    server.process().Signal(SIGKILL);
    auto code = server.process().Wait(std::chrono::seconds(30));
    writers.Join();
    ASSERT_EQ(code, 128 + SIGKILL);
    started = writers.next;
    acked = writers.acked;
  }
  // The restart waits for the orphaned cluster to finish stopping.
  ServerProcess again({"--data-dir", data});
  ASSERT_GT(again.port(), 0) << again.process().Stderr();
  auto stored = StoredPerBatch(again.address(), started, kPerBatch);
  int whole = 0;
  for (int b = 0; b < started; ++b) {
    if (acked.count(b)) {
      EXPECT_EQ(stored[b], kPerBatch) << "acknowledged batch " << b << " was lost";
    } else {
      EXPECT_TRUE(stored[b] == 0 || stored[b] == kPerBatch)
          << "batch " << b << " is half-written: " << stored[b];
    }
    whole += stored[b] == kPerBatch;
  }
  EXPECT_GE(whole, static_cast<int>(acked.size()));
}

// Whether `pid` is gone or another process (not a zombie left unreaped).
bool Reaped(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;
  const size_t close = line.rfind(')');
  return close == std::string::npos || line.substr(close + 2, 1) != "Z";
}

// kill -9 of the embedded postmaster under a writer: the server reaps and
// restarts it by itself, health says NOT_SERVING for the knowledge service
// (reads stay SERVING) and back, writes resume, and every acknowledged
// observation is there.
TEST(ServerOperation, AKilledEmbeddedPostmasterIsRestartedAndWritesResume) {
  constexpr int kPerBatch = 50;
  TempDir dir;
  ServerProcess server({"--data-dir", (dir.path() / "data").string()});
  ASSERT_GT(server.port(), 0);
  const pid_t pg = PostgresPid(server.process().Stderr());
  ASSERT_GT(pg, 0);
  std::atomic<bool> stop{false};
  std::atomic<bool> knowledge_down{false}, reads_down{false};
  TestThread health(
      [&] {
        Client c(ClientOptions{.address = server.address(), .max_attempts = 1});
        while (!stop) {
          auto k = c.Health("roar.v1.KnowledgeService");
          if (k.ok() && *k == ServingStatus::kNotServing) knowledge_down = true;
          auto r = c.Health("roar.v1.AffordanceService");
          if (!r.ok() || *r != ServingStatus::kServing) reads_down = true;
        }
      },
      [&] { stop = true; });
  Writers writers(server.address(), kPerBatch, /*keep_going=*/true);
  ASSERT_TRUE(roar::testing::WaitFor([&] { return writers.Acked() >= 5; },
                                     std::chrono::seconds(60)));
  const size_t acked_before = writers.Acked();
  const auto killed = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(pg, SIGKILL), 0);
  ASSERT_TRUE(roar::testing::WaitFor([&] { return knowledge_down.load(); },
                                     std::chrono::seconds(60)))
      << "health never said NOT_SERVING for roar.v1.KnowledgeService";
  ASSERT_TRUE(roar::testing::WaitFor(
      [&] {
        return server.process().Stderr().find("event=embedded_postgres_restarted") !=
               std::string::npos;
      },
      std::chrono::seconds(120)))
      << server.process().Stderr();
  ASSERT_TRUE(roar::testing::WaitFor([&] { return writers.Acked() > acked_before + 5; },
                                     std::chrono::seconds(120)))
      << "writes did not resume by themselves";
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  Client client(ClientOptions{.address = server.address()});
  ASSERT_TRUE(roar::testing::WaitFor(
      [&] {
        auto k = client.Health("roar.v1.KnowledgeService");
        return k.ok() && *k == ServingStatus::kServing;
      },
      std::chrono::seconds(60)));
  writers.Join();
  health.Join();
  EXPECT_FALSE(reads_down) << "reads are served from the read model throughout";
  EXPECT_TRUE(Reaped(pg)) << "the dead postmaster was left a zombie";
  const std::string log = server.process().Stderr();
  EXPECT_NE(log.find("event=embedded_postgres_died"), std::string::npos);
  EXPECT_NE(log.find("event=database_unavailable"), std::string::npos);
  EXPECT_NE(log.find("event=database_available"), std::string::npos);
  std::cout << "writes resumed " << seconds << " s after the kill\n";

  const int started = writers.next;
  std::vector<int> stored;
  // The read model catches up with what was committed.
  roar::testing::WaitFor(
      [&] {
        stored = StoredPerBatch(server.address(), started, kPerBatch);
        for (int b : writers.acked) {
          if (stored[b] != kPerBatch) return false;
        }
        return true;
      },
      std::chrono::seconds(60));
  for (int b = 0; b < started; ++b) {
    if (writers.acked.count(b)) {
      EXPECT_EQ(stored[b], kPerBatch) << "acknowledged batch " << b << " was lost";
    } else {
      EXPECT_TRUE(stored[b] == 0 || stored[b] == kPerBatch)
          << "batch " << b << " is half-written: " << stored[b];
    }
  }
}

// PostgreSQL killed (immediate shutdown, as a crash) and restarted under a
// mixed load: reads never fail, writes fail UNAVAILABLE and then resume, and
// every acknowledged observation is there afterwards.
TEST(ServerOperation, PostgresKilledAndRestartedUnderLoad) {
  constexpr int kPerBatch = 50;
  roar::testing::TestCluster cluster(/*tcp=*/false, /*durable=*/true);
  auto options = roar::testing::ServerOptionsFor(cluster.conninfo());
  auto started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  auto& server = *started;
  {
    Client setup(ClientOptions{.address = server->address()});
    ROAR_ASSERT_OK(setup.Observe(Batch(-1, 1)));
    ASSERT_TRUE(roar::testing::WaitFor([&] { return setup.GetAffordances("b-1o0").ok(); }));
  }
  std::atomic<bool> stop{false};
  std::atomic<int> reads{0}, failed_reads{0};
  TestThread reader(
      [&] {
        Client c(ClientOptions{.address = server->address(), .max_attempts = 1});
        while (!stop) {
          auto r = c.GetAffordances("b-1o0");
          r.ok() ? ++reads : ++failed_reads;
        }
      },
      [&] { stop = true; });
  Writers writers(server->address(), kPerBatch, /*keep_going=*/true);
  ASSERT_TRUE(roar::testing::WaitFor([&] { return writers.Acked() >= 5; },
                                     std::chrono::seconds(30)));
  cluster.pg().Kill();
  ASSERT_TRUE(roar::testing::WaitFor(
      [&] {
        std::lock_guard lock(writers.mu);
        return writers.failures[absl::StatusCode::kUnavailable] > 0;
      },
      std::chrono::seconds(30)));
  const int reads_while_down = reads;
  EXPECT_TRUE(roar::testing::WaitFor([&] { return reads.load() > reads_while_down + 10; },
                                     std::chrono::seconds(30)))
      << "reads are answered while PostgreSQL is down";
  ROAR_ASSERT_OK(cluster.pg().Restart());
  size_t acked_at_restart = writers.Acked();
  ASSERT_TRUE(roar::testing::WaitFor([&] { return writers.Acked() > acked_at_restart + 5; },
                                     std::chrono::seconds(30)))
      << "writes resume after the restart";
  writers.Join();
  reader.Join();

  EXPECT_EQ(failed_reads, 0) << "reads must never fail while PostgreSQL restarts";
  for (const auto& [code, count] : writers.failures) {
    EXPECT_EQ(code, absl::StatusCode::kUnavailable) << count << " writes failed with " << code;
  }
  ASSERT_TRUE(roar::testing::WaitFor([&] { return server->read_model_connected(); },
                                     std::chrono::seconds(10)));
  auto stored = StoredPerBatch(server->address(), writers.next, kPerBatch);
  for (int b : writers.acked) {
    EXPECT_EQ(stored[b], kPerBatch) << "acknowledged batch " << b << " was lost";
  }
  for (int b = 0; b < writers.next; ++b) {
    EXPECT_TRUE(stored[b] == 0 || stored[b] == kPerBatch) << "batch " << b << ": " << stored[b];
  }
}

// After the embedded cluster's restart the read model loads everything again
// (notifications sent while it was away are lost), but builds on the snapshot
// it has: nothing changed, nothing is rebuilt, and every object is still
// served.
TEST(ServerOperation, TheReloadAfterARestartRebuildsOnlyWhatChanged) {
  constexpr int kObjects = 30;
  TempDir dir;
  ServerProcess server({"--data-dir", (dir.path() / "data").string(), "--learners", "off"});
  ASSERT_GT(server.port(), 0);
  const pid_t pg = PostgresPid(server.process().Stderr());
  ASSERT_GT(pg, 0);
  Client client(ClientOptions{.address = server.address(), .deadline = std::chrono::seconds(60)});
  ROAR_ASSERT_OK(client.Observe(Batch(0, kObjects)));  // answered once served
  ASSERT_EQ(::kill(pg, SIGKILL), 0);
  // (The read model may reconnect before the supervisor logs the restart.)
  auto reloaded = [&] {
    const std::string log = server.process().Stderr();
    const size_t died = log.find("event=embedded_postgres_died");
    return died != std::string::npos &&
           log.find("event=read_model_loaded", died) != std::string::npos;
  };
  ASSERT_TRUE(roar::testing::WaitFor(reloaded, std::chrono::seconds(120)))
      << server.process().Stderr();
  const std::string log = server.process().Stderr();
  const size_t at = log.find("event=read_model_loaded", log.find("event=embedded_postgres_died"));
  const std::string line = log.substr(at, log.find('\n', at) - at);
  EXPECT_NE(line.find(" objects=" + std::to_string(kObjects) + " "), std::string::npos) << line;
  EXPECT_NE(line.find(" changed=0 "), std::string::npos) << line;
  for (int j = 0; j < kObjects; ++j) {
    EXPECT_TRUE(client.GetAffordances("b0o" + std::to_string(j)).ok()) << j;
  }
}

// The value of a counter in the server's /metrics (-1 if absent).
double Counter(int metrics_port, const std::string& name) {
  const std::string text = roar::testing::HttpGet(metrics_port, "/metrics");
  std::smatch m;
  if (!std::regex_search(text, m, std::regex("\\n" + name + " ([0-9.e+]+)"))) return -1;
  return std::stod(m[1]);
}

// An Observe sent while the database cannot be reached waits for it (within
// --write-retry and the call's deadline) and is then stored once, not
// refused with UNAVAILABLE.
TEST(ServerOperation, AnObserveWhileTheDatabaseIsDownWaitsForItAndIsStoredOnce) {
  constexpr int kPerBatch = 20;
  roar::testing::TestCluster cluster(/*tcp=*/false, /*durable=*/true);
  auto options = roar::testing::ServerOptionsFor(cluster.conninfo());
  options.write_retry = std::chrono::minutes(5);
  options.metrics_listen = "127.0.0.1:0";
  auto started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  auto& server = *started;
  Client client(ClientOptions{.address = server->address(),
                              .deadline = std::chrono::minutes(6),
                              .max_attempts = 1});
  ROAR_ASSERT_OK(client.Observe(Batch(0, kPerBatch)));
  cluster.pg().Kill();
  absl::Status written = absl::UnknownError("not answered");
  // (Should an assertion end the test early, the cluster is started again,
  // so that the waiting write returns and the thread joins.)
  TestThread writer([&] { written = client.Observe(Batch(1, kPerBatch)).status(); },
                    [&] { (void)cluster.pg().Restart(); });
  ASSERT_TRUE(roar::testing::WaitFor(
      [&] { return Counter(server->metrics_port(), "roar_observe_retries_total") > 0; },
      std::chrono::seconds(60)))
      << "the write did not wait for the database";
  ROAR_ASSERT_OK(cluster.pg().Restart());
  writer.Join();
  ROAR_EXPECT_OK(written);
  auto stored = StoredPerBatch(server->address(), 2, kPerBatch);
  EXPECT_EQ(stored[0], kPerBatch);
  EXPECT_EQ(stored[1], kPerBatch) << "stored once, although tried more than once";
}

}  // namespace
}  // namespace roar::server
