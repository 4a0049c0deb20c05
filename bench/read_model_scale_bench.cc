// roar-bench-read-model-scale: a real server (embedded PostgreSQL, gRPC on
// loopback) holding N objects x F facts, loaded with one COPY: how long the
// read model takes to reload them (the COPY's notification) and to load them
// at start; then one writer at R observations/s in batches of B, each Observe
// acknowledged once this server serves it (read-your-writes), and a reader
// at Q GetAffordances/s, with the incremental read model and, in a second
// server on the same data, with the full rebuild (the baseline).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <pqxx/pqxx>
#include <random>
#include <set>
#include <thread>

#include "absl/strings/str_format.h"
#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/server/server.h"

namespace {
namespace v1 = roar::v1;
using Clock = std::chrono::steady_clock;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t i = static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

std::string Name(int o) { return "object-" + std::to_string(o); }

std::unique_ptr<roar::server::Server> Start(const std::filesystem::path& dir, bool full,
                                            double* seconds) {
  roar::server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.data_dir = dir;
  o.durable = false;
  o.learning.learners.clear();
  o.read_model_full_rebuild = full;
  auto t0 = Clock::now();
  auto server = roar::server::Server::Start(o);
  if (!server.ok()) {
    std::cerr << "roar-bench-read-model-scale: " << server.status() << "\n";
    std::exit(1);
  }
  if (seconds) *seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return std::move(*server);
}

struct Run {
  std::vector<double> ack_ms;   // Observe: due -> acknowledged (committed and served)
  std::vector<double> read_ms;  // GetAffordances
  int read_errors = 0, write_errors = 0;
  double elapsed_s = 0;  // from the first due time to the last acknowledgement
  // Commit -> served, as the server counts it (roar_observe_served_seconds).
  double served_p50_ms = 0, served_p99_ms = 0;
};

Run Measure(roar::server::Server& server, int objects, int batch, double rate, double reads,
            double seconds, int writers) {
  Run run;
  std::atomic<bool> stop{false};
  std::thread reader([&] {
    roar::Client c(roar::ClientOptions{.address = server.address()});
    std::mt19937 rng(3);
    auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1 / reads));
    auto due = Clock::now();
    while (!stop) {
      std::this_thread::sleep_until(due);
      auto t0 = Clock::now();
      bool ok = c.GetAffordances(Name(static_cast<int>(rng() % objects))).ok();
      run.read_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      if (!ok) ++run.read_errors;
      due += period;
      if (due < Clock::now()) due = Clock::now();
    }
  });
  // `writers` threads share the schedule, so that a slow acknowledgement does
  // not hold the rate down (one client, calls in parallel).
  roar::Client w(roar::ClientOptions{.address = server.address()});
  std::mutex mu;
  std::vector<std::thread> threads;
  auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(batch / rate));
  auto begin = Clock::now();
  auto next_due = begin;
  for (int t = 0; t < writers; ++t) {
    threads.emplace_back([&, t] {
      std::mt19937 rng(11 + t);
      while (true) {
        Clock::time_point due;
        {
          std::lock_guard lock(mu);
          due = next_due;
          next_due += period;
        }
        if (due - begin >= std::chrono::duration<double>(seconds)) return;
        std::this_thread::sleep_until(due);
        v1::ObserveRequest req;
        for (int i = 0; i < batch; ++i) {
          auto* o = req.add_observations();
          o->set_object(Name(static_cast<int>(rng() % objects)));
          o->set_action("act" + std::to_string(rng() % 40));
          o->set_role("null");
          o->set_score((rng() % 100) / 100.0);
          o->set_source(v1::SOURCE_EXECUTION);
        }
        auto t0 = Clock::now();
        bool ok = w.Observe(req).ok();
        // From when it was due: a late start counts against the write.
        double ms =
            std::chrono::duration<double, std::milli>(Clock::now() - std::min(t0, due)).count();
        std::lock_guard lock(mu);
        if (!ok) ++run.write_errors;
        run.ack_ms.push_back(ms);
      }
    });
  }
  for (auto& th : threads) th.join();
  run.elapsed_s = std::chrono::duration<double>(Clock::now() - begin).count();
  stop = true;
  reader.join();
  const roar::server::LatencyHistogram served = server.write_served_latency();
  run.served_p50_ms = served.Quantile(0.5) * 1000;
  run.served_p99_ms = served.Quantile(0.99) * 1000;
  return run;
}

}  // namespace

int main(int argc, char** argv) {
  int objects = 10000, facts = 20, batch = 100, writers = 4;
  double rate = 10000, reads = 1000, seconds = 10, full_seconds = 10;
  std::string dir = "/tmp/roar-bench-read-model-scale";
  bool json = false;
  roar::cli::ArgParser args(
      "roar-bench-read-model-scale", "[options]",
      "A real server holding N objects x F facts: reload and start-up load times, then "
      "Observe (acknowledged once served) and GetAffordances latencies under one writer, with "
      "the incremental read model and with the full rebuild.");
  args.Option("objects", &objects, "N", "objects (loaded with one COPY)")
      .Option("facts", &facts, "N", "facts per object, over 200 (action, role) columns")
      .Option("batch", &batch, "N", "observations per Observe")
      .Option("rate", &rate, "OBS/S", "observations per second the writer sends")
      .Option("reads", &reads, "N/S", "GetAffordances per second meanwhile")
      .Option("writers", &writers, "N", "threads sharing the writer's schedule")
      .Option("seconds", &seconds, "S", "how long the incremental run writes")
      .Option("full-seconds", &full_seconds, "S", "how long the full-rebuild run writes (0: none)")
      .Option("dir", &dir, "DIR", "data directory of the embedded cluster (wiped first)")
      .Flag("json", &json, "print the results as JSON");
  if (auto exit_code = args.ParseMain(argc, argv)) return *exit_code;
  if (objects < 1 || facts < 1 || facts > 200 || batch < 1 || writers < 1 || rate <= 0 ||
      reads <= 0 || seconds <= 0 || full_seconds < 0) {
    std::cerr << "roar-bench-read-model-scale: need objects, batch >= 1, 1 <= facts <= 200, "
                 "rate, reads, seconds > 0\n";
    return 2;
  }
  std::filesystem::remove_all(dir);

  double start_empty_s = 0;
  auto server = Start(dir, false, &start_empty_s);
  const char* roles[] = {"null", "with", "from", "to", "on"};
  std::cerr << "loading " << objects << " objects x " << facts << " facts with COPY...\n";
  auto t0 = Clock::now();
  {
    pqxx::connection c(server->db_conninfo());
    pqxx::work tx(c);
    tx.exec(
        "INSERT INTO roar.actions(name) SELECT 'act' || i FROM generate_series(0, 39) i "
        "ON CONFLICT DO NOTHING");
    // Objects, in one statement (a reload, not N notifications).
    tx.exec_params(
        "INSERT INTO roar.objects(name) SELECT 'object-' || i "
        "FROM generate_series(0, $1 - 1) i",
        objects);
    pqxx::stream_to copy(tx, "roar.observations",
                         std::vector<std::string>{"object", "action", "role", "score", "source"});
    std::mt19937 rng(42);
    for (int o = 0; o < objects; ++o) {
      std::set<int> used;
      while (static_cast<int>(used.size()) < facts) used.insert(static_cast<int>(rng() % 200));
      std::string name = Name(o);
      for (int col : used) {
        copy << std::make_tuple(name, "act" + std::to_string(col / 5), std::string(roles[col % 5]),
                                (rng() % 1000) / 1000.0, std::string("import"));
      }
    }
    copy.complete();
    tx.commit();
  }
  const double copy_s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::cerr << "waiting for the read model to reload...\n";
  auto t1 = Clock::now();
  {
    roar::Client c(roar::ClientOptions{.address = server->address()});
    while (!c.GetAffordances(Name(objects - 1)).ok() || !c.GetAffordances(Name(0)).ok()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  const double reload_s = std::chrono::duration<double>(Clock::now() - t1).count();
  {
    pqxx::connection c(server->db_conninfo());
    pqxx::nontransaction n(c);
    n.exec("VACUUM ANALYZE");
    n.exec("CHECKPOINT");
  }
  server.reset();
  std::cerr << "restarting: start-up load...\n";
  double start_s = 0;
  server = Start(dir, false, &start_s);
  std::cerr << "incremental: writing for " << seconds << " s...\n";
  Run inc = Measure(*server, objects, batch, rate, reads, seconds, writers);
  server.reset();
  Run full;
  double start_full_s = 0;
  if (full_seconds > 0) {
    server = Start(dir, true, &start_full_s);
    std::cerr << "full rebuild: writing for " << full_seconds << " s...\n";
    full = Measure(*server, objects, batch, rate, reads, full_seconds, writers);
    server.reset();
  }
  auto achieved = [&](const Run& r, double) {
    return r.elapsed_s > 0 ? static_cast<double>(r.ack_ms.size()) * batch / r.elapsed_s : 0;
  };
  if (json) {
    auto run_json = [&](const Run& r, double secs) {
      return absl::StrFormat(
          "{\"obs_per_s\": %.0f, \"ack_ms_p50\": %.2f, \"ack_ms_p99\": %.2f, "
          "\"served_ms_p50\": %.2f, \"served_ms_p99\": %.2f, \"read_ms_p50\": %.3f, "
          "\"read_ms_p99\": %.3f, \"errors\": %d}",
          secs > 0 ? achieved(r, secs) : 0, Percentile(r.ack_ms, 0.5), Percentile(r.ack_ms, 0.99),
          r.served_p50_ms, r.served_p99_ms, Percentile(r.read_ms, 0.5), Percentile(r.read_ms, 0.99),
          r.read_errors + r.write_errors);
    };
    std::printf(
        "{\"objects\": %d, \"facts\": %d, \"copy_s\": %.2f, \"reload_s\": %.2f, \"start_s\": "
        "%.2f, \"incremental\": %s, \"full_rebuild\": %s}\n",
        objects, facts, copy_s, reload_s, start_s, run_json(inc, seconds).c_str(),
        run_json(full, full_seconds).c_str());
    return 0;
  }
  std::printf(
      "%d objects x %d facts: COPY %.1f s; read model reload after it %.1f s; server "
      "start (PostgreSQL, migrations, load) %.1f s (empty: %.1f s)\n",
      objects, facts, copy_s, reload_s, start_s, start_empty_s);
  std::printf(
      "writer %d obs per Observe at %.0f obs/s (%d threads), reader %.0f "
      "GetAffordances/s\n\n",
      batch, rate, writers, reads);
  std::printf(
      "| read model | obs/s reached | Observe ack p50 ms | ack p99 ms | commit -> served p50 ms "
      "| p99 ms | GetAffordances p50 ms | p99 ms | errors |\n"
      "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  auto row = [&](const char* name, const Run& r, double secs) {
    std::printf("| %s | %.0f | %.2f | %.2f | %.2f | %.2f | %.3f | %.3f | %d |\n", name,
                achieved(r, secs), Percentile(r.ack_ms, 0.5), Percentile(r.ack_ms, 0.99),
                r.served_p50_ms, r.served_p99_ms, Percentile(r.read_ms, 0.5),
                Percentile(r.read_ms, 0.99), r.read_errors + r.write_errors);
  };
  row("incremental", inc, seconds);
  if (full_seconds > 0) row("full rebuild (baseline)", full, full_seconds);
  return 0;
}
