// roar-bench-replication: replication lag between two sites on loopback —
// from the commit of an observation at site A to its being served through
// gRPC at site B — for single observations and for a backlog, and the
// catch-up rate. Each site is an embedded cluster (TCP for its peer) with its
// own roar-server in this process.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <pqxx/pqxx>
#include <thread>

#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/server/embedded_postgres.h"
#include "roar/server/server.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = roar::v1;

int FreePort() {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

struct Site {
  std::string name;
  int port = 0;
  std::unique_ptr<roar::server::Server> server;
  std::unique_ptr<roar::Client> client;
  std::string dsn() const {
    return "host=127.0.0.1 port=" + std::to_string(port) +
           " dbname=roar user=roar_replication password=bench-" + name;
  }
};

Site StartSite(const std::string& name, const std::filesystem::path& dir, bool durable,
               bool learning) {
  Site s;
  s.name = name;
  s.port = FreePort();
  roar::server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.data_dir = dir / name;
  o.durable = durable;
  o.site = name;
  o.pg_port = s.port;
  o.replication_password = "bench-" + name;
  if (!learning) o.learning.learners.clear();
  auto server = roar::server::Server::Start(o);
  if (!server.ok()) {
    std::cerr << "roar-bench-replication: " << server.status() << "\n";
    std::exit(1);
  }
  s.server = std::move(*server);
  s.client = std::make_unique<roar::Client>(roar::ClientOptions{.address = s.server->address()});
  return s;
}

v1::Observation Obs(const std::string& object) {
  v1::Observation o;
  o.set_object(object);
  o.set_action("stir");
  o.set_role("with");
  o.set_score(1);
  o.set_source(v1::SOURCE_EXECUTION);
  return o;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

}  // namespace

int main(int argc, char** argv) {
  int singles = 200, backlog = 10000, batch = 500;
  std::string dir = "/tmp/roar-bench-replication";
  bool durable = true, json = false, learning = true;
  roar::cli::ArgParser args("roar-bench-replication", "[options]",
                            "Measures replication lag between two sites (commit at A -> served "
                            "through gRPC at B) and the catch-up rate of a backlog.");
  args.Option("singles", &singles, "N", "single observations timed one by one")
      .Option("backlog", &backlog, "N", "observations written at A while site B is down")
      .Option("batch", &batch, "N", "observations per Observe for the backlog")
      .Option("dir", &dir, "DIR", "where the two clusters live (wiped first)")
      .Flag("durable", &durable, "fsync on (--no-durable for tmpfs-like speed)")
      .Flag("learning", &learning,
            "background training at both sites, as roar-server runs by default (--no-learning: "
            "off, to see what retraining on the arriving evidence costs the catch-up)")
      .Flag("json", &json, "print the results as JSON");
  if (auto exit_code = args.ParseMain(argc, argv)) return *exit_code;
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir);
  std::filesystem::permissions(dir, std::filesystem::perms(0755));

  std::cerr << "starting two sites...\n";
  Site a = StartSite("site-a", dir, durable, learning);
  Site b = StartSite("site-b", dir, durable, learning);
  v1::AddSiteRequest add;
  add.set_name(a.name);
  add.set_dsn(a.dsn());
  if (auto r = b.client->AddSite(add); !r.ok()) {
    std::cerr << "roar-bench-replication: " << r.status() << "\n";
    return 1;
  }
  auto served_at_b = [&](const std::string& object) {
    return b.client->GetAffordances(object).ok();
  };
  // Warm up: the initial copy and the apply worker running.
  {
    v1::ObserveRequest req;
    *req.add_observations() = Obs("warmup");
    if (auto r = a.client->Observe(req); !r.ok()) {
      std::cerr << "warm-up observation failed: " << r.status() << "\n";
      return 1;
    }
    while (!served_at_b("warmup")) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }

  std::cerr << "timing " << singles << " single observations...\n";
  std::vector<double> lags_ms;
  for (int i = 0; i < singles; ++i) {
    std::string object = "single" + std::to_string(i);
    v1::ObserveRequest req;
    *req.add_observations() = Obs(object);
    auto r = a.client->Observe(req);  // acknowledged after commit at A
    auto committed = Clock::now();
    if (!r.ok()) {
      std::cerr << "observe failed: " << r.status() << "\n";
      return 1;
    }
    while (!served_at_b(object)) std::this_thread::sleep_for(std::chrono::microseconds(500));
    lags_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - committed).count());
  }

  std::cerr << "backlog of " << backlog << " observations while site B is down...\n";
  const std::filesystem::path b_dir = std::filesystem::path(dir) / b.name;
  const int b_port = b.port;
  b.client.reset();
  b.server.reset();  // stops B's server and its cluster
  std::string last;
  for (int done = 0; done < backlog;) {
    v1::ObserveRequest req;
    for (int i = 0; i < batch && done < backlog; ++i, ++done) {
      last = "backlog" + std::to_string(done);
      *req.add_observations() = Obs(last);
    }
    if (auto r = a.client->Observe(req); !r.ok()) {
      std::cerr << "observe failed: " << r.status() << "\n";
      return 1;
    }
  }
  auto restarted = Clock::now();
  {
    roar::server::ServerOptions o;
    o.listen = "127.0.0.1:0";
    o.data_dir = b_dir;
    o.durable = durable;
    o.site = b.name;
    o.pg_port = b_port;
    o.replication_password = "bench-" + b.name;
    if (!learning) o.learning.learners.clear();
    auto server = roar::server::Server::Start(o);
    if (!server.ok()) {
      std::cerr << "roar-bench-replication: " << server.status() << "\n";
      return 1;
    }
    b.server = std::move(*server);
    b.client = std::make_unique<roar::Client>(roar::ClientOptions{.address = b.server->address()});
  }
  double started_s = std::chrono::duration<double>(Clock::now() - restarted).count();
  pqxx::connection bdb(b.server->db_conninfo());
  // When the rows are stored at B, and when B's server serves the last one.
  auto count_at_b = [&] {
    pqxx::work tx(bdb);
    return tx.exec1("SELECT count(*) FROM roar.observations WHERE object LIKE 'backlog%'")[0]
        .as<int64_t>();
  };
  int64_t received = 0;
  double first_row_s = -1;
  while ((received = count_at_b()) < backlog) {
    if (received > 0 && first_row_s < 0) {
      first_row_s = std::chrono::duration<double>(Clock::now() - restarted).count();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  double stored_s = std::chrono::duration<double>(Clock::now() - restarted).count();
  if (first_row_s < 0) first_row_s = stored_s;
  while (!served_at_b(last)) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  double catch_up_s = std::chrono::duration<double>(Clock::now() - restarted).count();
  received = count_at_b();
  // The apply rate: from the first backlog row stored to the last.
  double apply_s = std::max(stored_s - first_row_s, 1e-3);

  double p50 = Percentile(lags_ms, 0.5), p99 = Percentile(lags_ms, 0.99),
         max = Percentile(lags_ms, 1.0);
  double rate = backlog / apply_s;
  double overall_rate = backlog / catch_up_s;
  if (json) {
    std::cout << "{\"singles\":" << singles << ",\"lag_p50_ms\":" << p50
              << ",\"lag_p99_ms\":" << p99 << ",\"lag_max_ms\":" << max
              << ",\"backlog\":" << backlog << ",\"backlog_received\":" << received
              << ",\"stored_s\":" << stored_s << ",\"catch_up_s\":" << catch_up_s
              << ",\"catch_up_per_s\":" << rate << ",\"overall_per_s\":" << overall_rate
              << ",\"restart_s\":" << started_s << ",\"first_row_s\":" << first_row_s << "}\n";
  } else {
    std::printf("| measurement | value |\n|---|---:|\n");
    std::printf("| single observations: lag p50 (commit at A -> served at B) | %.1f ms |\n", p50);
    std::printf("| single observations: lag p99 | %.1f ms |\n", p99);
    std::printf("| single observations: lag max | %.1f ms |\n", max);
    std::printf("| backlog of %d: B restarted (cluster + server up) after | %.2f s |\n", backlog,
                started_s);
    std::printf("| backlog: first row stored at B after | %.2f s |\n", first_row_s);
    std::printf("| backlog: all rows stored at B after | %.2f s |\n", stored_s);
    std::printf("| backlog: last row served through gRPC at B after | %.2f s |\n", catch_up_s);
    std::printf("| catch-up rate (apply: first row to last) | %.0f observations/s |\n", rate);
    std::printf("| catch-up rate (from restart to all served) | %.0f observations/s |\n",
                overall_rate);
    std::printf("| backlog rows received at B (exactly once) | %lld of %d |\n",
                static_cast<long long>(received), backlog);
  }
  b.server.reset();
  a.server.reset();
  return received == backlog ? 0 : 1;
}
