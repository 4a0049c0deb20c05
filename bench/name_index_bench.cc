// Benchmark of turning named cells into ids, as roar-learn predict does:
// the vocabulary's name maps built once (VocabularyIndex) side by side with
// the baseline that rebuilt them for every cell (ToKeys on one cell at a time,
// what predict did before). Google Benchmark; items are cells.
#include <benchmark/benchmark.h>

#include <random>
#include <span>
#include <string>
#include <vector>

#include "roar/learners/evaluation.h"

namespace {

using roar::learners::NamedCell;
using roar::learners::Vocabulary;
using roar::learners::VocabularyIndex;

// A knowledge graph's vocabulary: `entities` heads (and tails) and 20
// relations, with `cells` random named cells over it.
struct Request {
  Vocabulary vocabulary;
  std::vector<NamedCell> cells;
};

Request Make(int entities, int cells) {
  Request r;
  r.vocabulary.kind = roar::learners::TensorKind::kGraph;
  for (int i = 0; i < entities; ++i) r.vocabulary.objects.push_back("entity-" + std::to_string(i));
  for (int i = 0; i < 20; ++i) r.vocabulary.actions.push_back("Relation" + std::to_string(i));
  r.vocabulary.roles = r.vocabulary.objects;
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> entity(0, entities - 1), relation(0, 19);
  for (int i = 0; i < cells; ++i) {
    r.cells.push_back(NamedCell{r.vocabulary.objects[static_cast<size_t>(entity(rng))],
                                r.vocabulary.actions[static_cast<size_t>(relation(rng))],
                                r.vocabulary.roles[static_cast<size_t>(entity(rng))]});
  }
  return r;
}

// The index built once per request, then one lookup per cell.
void BM_IndexOnce(benchmark::State& state) {
  const Request r = Make(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  for (auto _ : state) {
    const VocabularyIndex index(r.vocabulary);
    for (const NamedCell& c : r.cells) benchmark::DoNotOptimize(index.Find(c));
  }
  state.SetItemsProcessed(state.iterations() * state.range(1));
}

// Baseline: the maps rebuilt for every cell.
void BM_MapsPerCell(benchmark::State& state) {
  const Request r = Make(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  for (auto _ : state) {
    for (const NamedCell& c : r.cells) {
      benchmark::DoNotOptimize(
          roar::learners::ToKeys(r.vocabulary, std::span<const NamedCell>(&c, 1)));
    }
  }
  state.SetItemsProcessed(state.iterations() * state.range(1));
}

// 276 entities as THOR_U's request of 112,765 cells; 10,000 cells a request.
BENCHMARK(BM_IndexOnce)->Args({276, 10000})->Args({2760, 10000})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MapsPerCell)->Args({276, 10000})->Args({2760, 10000})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
