// Micro-benchmarks of the read model's queries (no RPC): the CPU cost of
// answering GetAffordances and FindSubstitutes from a snapshot, with and
// without serialising the reply.
#include <benchmark/benchmark.h>

#include <random>

#include "read/affordance_queries.h"
#include "read/read_model.h"

namespace {
using namespace roar::server;

// 10,000 objects x 20 facts over 200 columns, a predicate per column.
const Snapshot& Knowledge() {
  static std::shared_ptr<const Snapshot> snap = [] {
    std::mt19937 rng(42);
    SnapshotBuilder b(std::make_shared<Snapshot>());
    std::vector<std::tuple<std::string, std::string, std::string>> preds;
    const char* roles[] = {"null", "with", "from", "to", "on"};
    for (int c = 0; c < 200; ++c) {
      preds.emplace_back("act" + std::to_string(c / 5), roles[c % 5], "p" + std::to_string(c));
    }
    for (int o = 0; o < 10000; ++o) {
      std::vector<CellFact> facts;
      std::set<int> used;
      while (used.size() < 20) used.insert(static_cast<int>(rng() % 200));
      for (int c : used) {
        Belief bel;
        bel.score = 0.5 + (rng() % 500) / 1000.0;
        bel.confidence = 0.5;
        bel.total_weight = 1;
        bel.observation_count = 1;
        bel.per_source[static_cast<int>(Source::kImport)] = 1;
        facts.push_back({std::get<0>(preds[c]), std::get<1>(preds[c]), bel});
      }
      b.SetFacts("obj" + std::to_string(o), std::move(facts));
    }
    b.SetPredicates(preds);
    return std::shared_ptr<const Snapshot>(b.Build(1));
  }();
  return *snap;
}

void BM_GetAffordances(benchmark::State& state) {
  const Snapshot& s = Knowledge();
  const bool serialise = state.range(0) != 0;
  uint64_t i = 0;
  std::string out;
  for (auto _ : state) {
    roar::v1::GetAffordancesRequest req;
    req.set_object("obj" + std::to_string((i++ * 7919) % 10000));
    roar::v1::GetAffordancesResponse resp;
    benchmark::DoNotOptimize(GetAffordances(s, req, &resp));
    if (serialise) resp.SerializeToString(&out);
  }
}
BENCHMARK(BM_GetAffordances)->Arg(0)->Arg(1);

// What the server's raw GetAffordances handler does for a default request:
// the object's cached reply bytes plus its revision.
void BM_GetAffordancesCached(benchmark::State& state) {
  const Snapshot& s = Knowledge();
  uint64_t i = 0;
  for (auto _ : state) {
    const ObjectEntry* e = s.Find("obj" + std::to_string((i++ * 7919) % 10000));
    auto bytes = DefaultReply(s, *e);
    std::string tail;
    AppendRevision(s.revision, &tail);
    benchmark::DoNotOptimize(bytes->size() + tail.size());
  }
}
BENCHMARK(BM_GetAffordancesCached);

void BM_FindSubstitutes(benchmark::State& state) {
  const Snapshot& s = Knowledge();
  const bool serialise = state.range(0) != 0;
  std::mt19937 rng(1);
  std::vector<roar::v1::FindSubstitutesRequest> reqs(static_cast<size_t>(state.range(1)));
  for (auto& r : reqs) {
    r.set_missing_object("obj" + std::to_string(rng() % 10000));
    for (int k = 0; k < 50; ++k) r.add_scene_objects("obj" + std::to_string(rng() % 10000));
  }
  uint64_t i = 0;
  std::string out;
  for (auto _ : state) {
    roar::v1::FindSubstitutesResponse resp;
    benchmark::DoNotOptimize(FindSubstitutes(s, reqs[i++ % reqs.size()], QueryLimits{}, &resp));
    if (serialise) resp.SerializeToString(&out);
  }
  state.counters["reply_bytes"] = static_cast<double>(out.size());
}
// Args: serialise the reply (0/1), number of distinct scenes cycled through
// (1: one robot's scene, hot in cache; 64: scenes spread over the knowledge).
BENCHMARK(BM_FindSubstitutes)->Args({0, 1})->Args({0, 64})->Args({1, 64});

}  // namespace

BENCHMARK_MAIN();
