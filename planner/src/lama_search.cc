// A LAMA-style satisficing search ("lama", Richter and Westphal 2010): lazy
// greedy best-first search with the FF and landmark-count heuristics, each
// with a second open list for its preferred operators (four lists taken in
// turn, the preferred ones boosted by 1000 turns whenever a heuristic value
// improves), then an anytime phase: every plan found is made cheaper
// around itself first (action elimination and plan neighbourhood graph
// search, plan_improvement.h), then restarting lazy weighted A* (w = 5, 3,
// 2, 1, 1, ...) with the real action costs, pruning every path at least as
// expensive as the best plan so far, until the improvement budget, the
// termination condition, or an iteration that exhausts its states (which
// proves the plan optimal).
#include <algorithm>
#include <limits>
#include <map>
#include <memory>

#include "absl/strings/str_cat.h"
#include "landmarks.h"
#include "plan_improvement.h"
#include "relaxation.h"
#include "roar/common/status.h"
#include "search_common.h"

namespace roar::planner {
namespace {

constexpr int32_t kDeadState = INT32_MIN;
constexpr int64_t kBoost = 1000;
// The largest plan neighbourhood of the anytime phase: a few tens of MB, a
// second or two to build.
constexpr int64_t kNeighbourhoodStates = 500'000;

// Open list of lazily evaluated successors (parent state and operator),
// first in first out among equal keys. 8 bytes per entry.
class OpenList {
 public:
  struct Entry {
    uint32_t parent;
    int32_t op;
  };
  bool empty() const { return size_ == 0; }
  size_t size() const { return size_; }
  void push(int64_t key, Entry e) {
    // Successors of one state mostly share a key: look its bucket up once.
    if (last_ == nullptr || key != last_key_) {
      last_ = &buckets_[key];
      last_key_ = key;
    }
    last_->items.push_back(e);
    ++size_;
  }
  // Removes the oldest entry with the smallest key.
  Entry pop() {
    auto it = buckets_.begin();
    Bucket& b = it->second;
    Entry e = b.items[b.head++];
    if (b.head == b.items.size()) {
      if (last_ == &b) last_ = nullptr;
      buckets_.erase(it);
    } else if (b.head >= 4096 && b.head * 2 >= b.items.size()) {
      // A bucket that keeps being refilled: drop what was taken.
      b.items.erase(b.items.begin(), b.items.begin() + static_cast<std::ptrdiff_t>(b.head));
      b.head = 0;
    }
    --size_;
    return e;
  }

 private:
  struct Bucket {
    std::vector<Entry> items;
    size_t head = 0;
  };
  std::map<int64_t, Bucket> buckets_;
  size_t size_ = 0;
  Bucket* last_ = nullptr;
  int64_t last_key_ = 0;
};

// The outcome of one iteration.
struct Iteration {
  SearchStatus status = SearchStatus::kUnsolvable;
  std::vector<int> plan;
  int64_t cost = 0;
};

class LamaSearch final : public SearchEngine {
 public:
  LamaSearch(double anytime_seconds, bool symmetry)
      : anytime_seconds_(anytime_seconds), symmetry_(symmetry) {}

  absl::StatusOr<SearchResult> Search(const Task& task, const TerminationCondition& stop) override {
    TerminationCondition clock;
    SearchResult result;
    SuccessorGenerator successors(task);
    const StateSymmetries symmetries = FindSymmetries(task, symmetry_, &result.stats);
    // The first iteration counts actions (guidance, not cost); the anytime
    // phase needs the real costs when the task has them.
    std::unique_ptr<Heuristic> ff = MakeRelaxationHeuristic(task, RelaxationHeuristic::kFf);
    std::unique_ptr<Heuristic> lm = MakeLandmarkCount(task, /*unit_cost=*/true);
    Heuristic* unit[2] = {ff.get(), lm.get()};
    const double never = std::numeric_limits<double>::infinity();
    ROAR_ASSIGN_OR_RETURN(Iteration first, Run(task, successors, symmetries, unit, /*weight=*/-1,
                                               /*bound=*/std::numeric_limits<int64_t>::max(), stop,
                                               clock, never, &result.stats));
    result.stats.seconds = clock.ElapsedSeconds();
    if (first.status != SearchStatus::kSolved) {
      result.status = first.status;
      return result;
    }
    result.status = SearchStatus::kSolved;
    result.plan = std::move(first.plan);
    result.cost = first.cost;
    result.stats.first_cost = result.cost;
    result.stats.first_length = static_cast<int64_t>(result.plan.size());
    result.stats.first_seconds = result.stats.seconds;
    result.stats.first_expanded = result.stats.expanded;
    const double give_up_at = clock.ElapsedSeconds() + anytime_seconds_;
    // Each new plan is first made cheaper around itself (action elimination
    // and PNGS); the restarts then only look for plans cheaper than that.
    const bool can_improve = !task.HasArtificialOperators();
    auto improve = [&]() {
      if (!can_improve || anytime_seconds_ <= 0) return false;
      PlanImprovementStatistics s;
      int64_t cost = 0;
      // At most half of what is left, so that the restarts keep their share.
      const double now = clock.ElapsedSeconds();
      result.plan = ImprovePlan(
          task, successors, std::move(result.plan), stop, clock,
          {.give_up_at = now + (give_up_at - now) / 2,
           .max_states = kNeighbourhoodStates,
           .expansions_before = result.stats.expanded + result.stats.improvement_states},
          &cost, &s);
      result.stats.improvement_states += s.states;
      result.stats.improvements += s.eliminations + s.neighbourhoods;
      result.cost = cost;
      return s.proved_optimal;
    };
    if (improve()) result.stats.proved_optimal = true;

    std::unique_ptr<Heuristic> ff_cost, lm_cost;
    Heuristic* costed[2] = {ff.get(), lm.get()};
    if (!task.unit_cost) {
      ff_cost = MakeRelaxationHeuristic(task, RelaxationHeuristic::kFfCost);
      lm_cost = MakeLandmarkCount(task, /*unit_cost=*/false);
      costed[0] = ff_cost.get();
      costed[1] = lm_cost.get();
    }
    static constexpr int64_t kWeights[] = {5, 3, 2, 1};
    for (int i = 0; result.cost > 0 && !result.stats.proved_optimal; ++i) {
      int64_t w = kWeights[std::min<size_t>(i, std::size(kWeights) - 1)];
      ROAR_ASSIGN_OR_RETURN(Iteration next,
                            Run(task, successors, symmetries, costed, w, result.cost, stop, clock,
                                give_up_at, &result.stats));
      if (next.status == SearchStatus::kUnsolvable) {
        result.stats.proved_optimal = true;  // nothing cheaper exists
        break;
      }
      if (next.status != SearchStatus::kSolved) break;  // out of time or memory
      result.plan = std::move(next.plan);
      result.cost = next.cost;
      ++result.stats.improvements;
      if (improve()) result.stats.proved_optimal = true;
    }
    if (result.cost == 0) result.stats.proved_optimal = true;
    result.stats.seconds = clock.ElapsedSeconds();
    return result;
  }

 private:
  // One lazy best-first search: greedy on h when weight < 0, otherwise on
  // g + weight * h. Only paths cheaper than `bound` are followed. Ends with
  // kSolved, kUnsolvable (exhausted), or the reason to stop (the clock
  // passing `give_up_at` counts as kTimeLimit).
  absl::StatusOr<Iteration> Run(const Task& task, const SuccessorGenerator& successors,
                                const StateSymmetries& symmetries, Heuristic* const (&h)[2],
                                int64_t weight, int64_t bound, const TerminationCondition& stop,
                                const TerminationCondition& clock, double give_up_at,
                                SearchStatistics* stats) {
    Iteration out;
    StateRegistry registry(task.num_facts(), /*store_g=*/true);
    const size_t words = std::max<size_t>(registry.num_words(), 1);
    std::vector<uint64_t> state = InitialState(task, words), parent(words);
    symmetries.Canonicalize(state.data());
    OpenList open[4];  // FF, FF preferred, landmarks, landmarks preferred
    auto record = [&]() {
      SearchStatistics s;
      RecordRegistry(registry, &s);
      if (s.stored_states >= stats->stored_states) {
        stats->stored_states = s.stored_states;
        stats->registry_bytes = s.registry_bytes;
        stats->bytes_per_state = s.bytes_per_state;
        stats->allocated_bytes_per_state = s.allocated_bytes_per_state;
        stats->packed_state_bytes = s.packed_state_bytes;
      }
    };
    auto finish = [&](SearchStatus status) {
      out.status = status;
      record();
      return out;
    };
    uint32_t init = registry.Insert(state.data()).first;
    registry.set_g(init, 0);
    std::vector<int> preferred[2], applicable;
    int64_t value[2];
    for (int i = 0; i < 2; ++i) value[i] = h[i]->Evaluate(state.data(), &preferred[i]);
    ++stats->evaluated;
    if (stats->initial_h < 0) stats->initial_h = value[0] == Heuristic::kDeadEnd ? -1 : value[0];
    if (IsGoal(task, state.data())) return finish(SearchStatus::kSolved);
    if (value[0] == Heuristic::kDeadEnd || value[1] == Heuristic::kDeadEnd) {
      return finish(SearchStatus::kUnsolvable);
    }
    int64_t best[2] = {value[0], value[1]};
    int64_t turns[4] = {0, 0, 0, 0};
    std::vector<uint32_t> is_preferred(task.operators.size(), 0);
    uint32_t stamp = 0;
    auto expand = [&](uint32_t id, int64_t g) {
      ++stats->expanded;
      ++stamp;
      for (const auto& list : preferred) {
        for (int op : list) is_preferred[op] = stamp;
      }
      successors.Applicable(state.data(), &applicable);
      if (!symmetries.empty()) symmetries.Prepare(state.data());
      for (int op : applicable) {
        bool pref = is_preferred[op] == stamp;
        // One of the operators whose successors are symmetric (preferred
        // ones are all kept: the heuristic named them).
        if (!pref && symmetries.IsRedundant(task.operators[op])) continue;
        ++stats->generated;
        int64_t g2 = g + task.operators[op].cost;
        if (g2 >= bound) continue;
        for (int i = 0; i < 2; ++i) {
          int64_t key = weight < 0 ? value[i] : g2 + weight * value[i];
          open[2 * i].push(key, {id, op});
          if (pref) open[2 * i + 1].push(key, {id, op});
        }
      }
    };
    expand(init, 0);
    for (uint64_t pops = 0;; ++pops) {
      if ((pops & 31) == 0) {
        size_t entries = 0;
        for (const OpenList& l : open) entries += l.size();
        auto memory =
            static_cast<int64_t>(registry.allocated_bytes() + entries * sizeof(OpenList::Entry));
        // The neighbourhoods' states count against the expansion budget too.
        if (auto why = stop.Check(stats->expanded + stats->improvement_states, memory)) {
          return finish(*why);
        }
        if (clock.ElapsedSeconds() > give_up_at) return finish(SearchStatus::kTimeLimit);
      }
      int q = -1;
      for (int i = 0; i < 4; ++i) {
        if (!open[i].empty() && (q < 0 || turns[i] < turns[q])) q = i;
      }
      if (q < 0) return finish(SearchStatus::kUnsolvable);
      OpenList::Entry e = open[q].pop();
      ++turns[q];
      int32_t gp = registry.g(e.parent);
      if (gp == kDeadState) continue;
      int64_t g2 = static_cast<int64_t>(gp) + task.operators[e.op].cost;
      if (g2 >= bound) continue;  // the parent was reached more cheaply since
      if (g2 >= INT32_MAX) return absl::OutOfRangeError("plan cost exceeds 2^31");
      registry.Unpack(e.parent, parent.data());
      ApplyOperator(task, e.op, parent.data(), words, state.data());
      symmetries.Canonicalize(state.data());
      auto [id, fresh] = registry.Insert(state.data());
      if (!fresh) {
        int32_t old = registry.g(id);
        // Greedy search never reopens; weighted A* takes cheaper paths up.
        if (weight < 0 || old == kDeadState || g2 >= old) continue;
        ++stats->reopened;
      }
      registry.set_g(id, static_cast<int32_t>(g2));
      registry.set_parent(id, e.parent);
      if (IsGoal(task, state.data())) {
        ROAR_ASSIGN_OR_RETURN(out.plan,
                              ExtractPlan(task, registry, successors, id, &out.cost, &symmetries));
        return finish(SearchStatus::kSolved);
      }
      for (int i = 0; i < 2; ++i) value[i] = h[i]->Evaluate(state.data(), &preferred[i]);
      ++stats->evaluated;
      if (value[0] == Heuristic::kDeadEnd || value[1] == Heuristic::kDeadEnd) {
        registry.set_g(id, kDeadState);
        continue;
      }
      bool progress = false;
      for (int i = 0; i < 2; ++i) {
        if (value[i] < best[i]) {
          best[i] = value[i];
          progress = true;
        }
      }
      if (progress) {
        turns[1] -= kBoost;
        turns[3] -= kBoost;
      }
      expand(id, g2);
    }
  }

  double anytime_seconds_;
  bool symmetry_;
};

absl::StatusOr<std::unique_ptr<SearchEngine>> MakeLama(const SearchOptions& options) {
  if (!options.heuristic.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("lama uses its own heuristics (ff and lmcount); drop --heuristic '",
                     options.heuristic, "'"));
  }
  if (!(options.anytime_seconds >= 0)) {
    return absl::InvalidArgumentError("the anytime budget must not be negative");
  }
  return std::make_unique<LamaSearch>(options.anytime_seconds, options.symmetry);
}

const SearchRegistrar kLama(
    "lama",
    "LAMA-style: lazy greedy search with FF and landmark count, preferred-operator queues, "
    "then restarting weighted A* (w = 5, 3, 2, 1) that improves the plan cost (--anytime S)",
    &MakeLama);

}  // namespace
}  // namespace roar::planner
