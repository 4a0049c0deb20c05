// roar-bench-snapshot: the read model at scale, in one process (no database,
// no RPC): what it costs to apply a batch of changed objects to a snapshot of
// N objects, incrementally (sharded copy-on-write) and by the full rebuild
// (the baseline: every shard and posting list built anew), while a reader
// answers GetAffordances as the server's handler does; the memory per fact
// and per prediction; the time to build the first snapshot.
#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "read/affordance_queries.h"
#include "read/read_model.h"
#include "roar/common/args.h"

namespace {
using namespace roar::server;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// Resident set size of this process in bytes (after giving freed pages back).
double Rss() {
  ::malloc_trim(0);
  std::ifstream f("/proc/self/statm");
  long pages = 0, resident = 0;
  f >> pages >> resident;
  return static_cast<double>(resident) * 4096.0;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t i = static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

struct Knowledge {
  int objects = 0;
  int facts = 0;
  int columns = 0;
  std::vector<std::tuple<std::string, std::string, std::string>> predicates;
  std::string Name(int o) const { return "object-" + std::to_string(o); }
  // The facts of object o (deterministic), with a version salt for changes.
  std::vector<CellFact> Facts(int o, uint32_t salt) const {
    std::mt19937 rng(static_cast<uint32_t>(o) * 2654435761u);
    std::set<int> used;
    while (static_cast<int>(used.size()) < facts) used.insert(static_cast<int>(rng() % columns));
    std::vector<CellFact> out;
    out.reserve(used.size());
    for (int c : used) {
      Belief b;
      b.score = ((rng() + salt) % 1000) / 1000.0;
      b.confidence = 0.5;
      b.total_weight = 1;
      b.observation_count = 1;
      b.per_source[static_cast<int>(Source::kImport)] = 1;
      b.last_observed_us = 1700000000000000 + salt;
      out.push_back({std::get<0>(predicates[c]), std::get<1>(predicates[c]), b});
    }
    return out;
  }
  std::vector<CellPrediction> Predictions(int o, int n) const {
    std::mt19937 rng(static_cast<uint32_t>(o) * 40503u + 7);
    std::vector<CellPrediction> out;
    std::set<int> used;
    while (static_cast<int>(used.size()) < n) used.insert(static_cast<int>(rng() % columns));
    for (int c : used) {
      out.push_back({Name(o), std::get<0>(predicates[c]), std::get<1>(predicates[c]),
                     (rng() % 1000) / 1000.0, 0.4});
    }
    return out;
  }
};

struct Phase {
  std::vector<double> apply_ms;  // per batch: builder + Build + Set
  std::vector<double> lag_ms;    // per batch: due -> served (apply plus queueing)
  std::vector<double> read_us;   // GetAffordances latencies meanwhile
  size_t batches = 0;
};

}  // namespace

int main(int argc, char** argv) {
  int objects = 1000000, facts = 20, columns = 200, predictions = 50, batch = 100;
  double seconds = 10, rate = 10000, reads = 1000;
  int full_batches = 10;
  bool json = false;
  roar::cli::ArgParser args(
      "roar-bench-snapshot", "[options]",
      "The read model at scale, in-process: applying batches of changed objects incrementally "
      "vs by the full rebuild, GetAffordances latency meanwhile, memory per fact and "
      "prediction, time to build the first snapshot.");
  args.Option("objects", &objects, "N", "objects in the snapshot")
      .Option("facts", &facts, "N", "known facts per object")
      .Option("columns", &columns, "N", "(action, role) columns, each with a predicate")
      .Option("predictions", &predictions, "N", "predictions of the active model per object")
      .Option("batch", &batch, "N", "objects changed per batch (one observation each)")
      .Option("rate", &rate, "OBS/S", "observations per second the writer applies")
      .Option("reads", &reads, "N/S", "GetAffordances per second during the writes")
      .Option("seconds", &seconds, "S", "how long the incremental writer runs")
      .Option("full-batches", &full_batches, "N", "batches applied by the full rebuild (baseline)")
      .Flag("json", &json, "print the results as JSON");
  if (auto exit_code = args.ParseMain(argc, argv)) return *exit_code;
  if (objects < 1 || facts < 1 || columns < facts || predictions < 0 || predictions > columns ||
      batch < 1 || rate <= 0 || reads <= 0 || seconds <= 0 || full_batches < 0) {
    std::cerr << "roar-bench-snapshot: need objects, batch >= 1, facts <= columns, predictions "
                 "<= columns, rate, reads, seconds > 0\n";
    return 2;
  }
  Knowledge k;
  k.objects = objects;
  k.facts = facts;
  k.columns = columns;
  const char* roles[] = {"null", "with", "from", "to", "on"};
  for (int c = 0; c < columns; ++c)
    k.predicates.emplace_back("act" + std::to_string(c / 5), roles[c % 5], "p" + std::to_string(c));

  // The first snapshot, as the change feed builds it from a full load.
  const double rss0 = Rss();
  std::cerr << "building " << objects << " objects x " << facts << " facts...\n";
  auto t0 = Clock::now();
  std::shared_ptr<const Snapshot> snap;
  {
    SnapshotBuilder b(std::make_shared<Snapshot>());
    b.set_full_rebuild(true);
    b.SetPredicates(k.predicates);
    for (int o = 0; o < objects; ++o) b.SetFacts(k.Name(o), k.Facts(o, 0));
    snap = b.Build(1);
  }
  const double build_facts_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const double rss_facts = Rss();
  double build_predictions_s = 0, rss_predictions = rss_facts;
  if (predictions > 0) {
    std::cerr << "adding " << predictions << " predictions per object...\n";
    auto t1 = Clock::now();
    SnapshotBuilder b(snap);
    b.set_full_rebuild(true);
    for (int o = 0; o < objects; ++o) b.SetPredictions(k.Name(o), k.Predictions(o, predictions));
    auto next = b.Build(2);
    snap.reset();
    snap = std::move(next);
    build_predictions_s = std::chrono::duration<double>(Clock::now() - t1).count();
    rss_predictions = Rss();
  }
  const double bytes_per_fact = (rss_facts - rss0) / (static_cast<double>(objects) * facts);
  const double bytes_per_prediction =
      predictions > 0 ? (rss_predictions - rss_facts) / (static_cast<double>(objects) * predictions)
                      : 0;

  SnapshotHolder holder;
  holder.Set(snap);
  snap.reset();
  uint64_t revision = 2;

  auto run = [&](bool full, double run_seconds, size_t max_batches) {
    Phase ph;
    std::atomic<bool> stop{false};
    std::thread reader([&] {
      std::mt19937 rng(99);
      auto period =
          std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / reads));
      auto due = Clock::now();
      while (!stop) {
        std::this_thread::sleep_until(due);
        auto start = Clock::now();
        auto s = holder.Get();
        const ObjectEntry* e = s->Find(k.Name(static_cast<int>(rng() % objects)));
        std::string tail;
        if (e != nullptr) {
          auto bytes = DefaultReply(*s, *e);
          AppendRevision(s->revision, &tail);
          if (bytes->empty()) std::abort();
        }
        ph.read_us.push_back(
            std::chrono::duration<double, std::micro>(Clock::now() - start).count());
        due += period;
      }
    });
    std::mt19937 rng(full ? 7 : 5);
    auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(batch / rate));
    auto begin = Clock::now();
    auto due = begin;
    while (Clock::now() - begin < std::chrono::duration<double>(run_seconds) &&
           ph.batches < max_batches) {
      // The batch's rows as the feed has them after its query (not timed).
      std::vector<std::pair<std::string, std::vector<CellFact>>> rows;
      for (int i = 0; i < batch; ++i) {
        int o = static_cast<int>(rng() % objects);
        rows.emplace_back(k.Name(o), k.Facts(o, static_cast<uint32_t>(revision + 1)));
      }
      std::this_thread::sleep_until(due);
      auto start = Clock::now();
      SnapshotBuilder b(holder.Get());
      b.set_full_rebuild(full);
      for (auto& [name, facts] : rows) b.SetFacts(name, std::move(facts));
      auto next = b.Build(++revision);
      holder.Set(std::move(next));
      auto end = Clock::now();
      ph.apply_ms.push_back(Ms(end - start));
      ph.lag_ms.push_back(Ms(end - due));
      ++ph.batches;
      due += period;
      if (due < end) due = end;  // behind: the next batch is due now
    }
    stop = true;
    reader.join();
    return ph;
  };
  std::cerr << "incremental writer for " << seconds << " s...\n";
  Phase inc = run(false, seconds, static_cast<size_t>(-1));
  std::cerr << "full rebuild writer for " << full_batches << " batches...\n";
  Phase full = run(true, 1e9, static_cast<size_t>(full_batches));

  auto row = [&](const char* name, const Phase& p) {
    std::printf("| %s | %zu | %.2f | %.2f | %.2f | %.2f | %.1f | %.1f |\n", name, p.batches,
                Percentile(p.apply_ms, 0.5), Percentile(p.apply_ms, 0.99),
                Percentile(p.lag_ms, 0.5), Percentile(p.lag_ms, 0.99), Percentile(p.read_us, 0.5),
                Percentile(p.read_us, 0.99));
  };
  if (json) {
    auto obj = [&](const Phase& p) {
      char buf[512];
      std::snprintf(buf, sizeof buf,
                    "{\"batches\": %zu, \"apply_ms_p50\": %.3f, \"apply_ms_p99\": %.3f, "
                    "\"served_ms_p50\": %.3f, \"served_ms_p99\": %.3f, \"read_us_p50\": %.2f, "
                    "\"read_us_p99\": %.2f}",
                    p.batches, Percentile(p.apply_ms, 0.5), Percentile(p.apply_ms, 0.99),
                    Percentile(p.lag_ms, 0.5), Percentile(p.lag_ms, 0.99),
                    Percentile(p.read_us, 0.5), Percentile(p.read_us, 0.99));
      return std::string(buf);
    };
    std::printf(
        "{\"objects\": %d, \"facts\": %d, \"predictions\": %d, \"build_facts_s\": %.3f, "
        "\"build_predictions_s\": %.3f, \"bytes_per_fact\": %.1f, \"bytes_per_prediction\": "
        "%.1f, \"incremental\": %s, \"full_rebuild\": %s}\n",
        objects, facts, predictions, build_facts_s, build_predictions_s, bytes_per_fact,
        bytes_per_prediction, obj(inc).c_str(), obj(full).c_str());
    return 0;
  }
  std::printf("%d objects x %d facts over %d columns, %d predictions per object\n", objects, facts,
              columns, predictions);
  std::printf(
      "first snapshot: facts %.2f s, predictions %.2f s; memory %.1f bytes/fact, %.1f "
      "bytes/prediction (resident, the snapshot's share)\n",
      build_facts_s, build_predictions_s, bytes_per_fact, bytes_per_prediction);
  std::printf("writer: %d objects per batch at %.0f obs/s; reader: GetAffordances at %.0f/s\n\n",
              batch, rate, reads);
  std::printf(
      "| apply | batches | apply p50 ms | apply p99 ms | due→served p50 ms | "
      "due→served p99 ms | read p50 µs | read p99 µs "
      "|\n|---|---:|---:|---:|---:|---:|---:|---:|\n");
  row("incremental", inc);
  row("full rebuild (baseline)", full);
  return 0;
}
