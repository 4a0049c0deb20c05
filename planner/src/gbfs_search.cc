// Greedy best-first search with deferred (lazy) evaluation and a second
// open list for helpful actions ("gbfs-ff", FF by default).
//
// Deferred evaluation computes h only for states that are popped, not for
// every generated successor: with FF, evaluation dominates the run time and
// most successors are never looked at, so this is the fastest variant on
// large branching factors (it is what LAMA and Fast Downward's lazy greedy do).
// Successors are queued with their parent's h; the helpful-action queue gets
// 1000 extra turns whenever the best h improves.
#include <memory>
#include <random>

#include "roar/common/status.h"
#include "search_common.h"

namespace roar::planner {
namespace {

constexpr double kEpsilon = 0.2;

class GreedySearch final : public SearchEngine {
 public:
  GreedySearch(std::string heuristic, bool lazy, bool symmetry)
      : heuristic_(std::move(heuristic)), lazy_(lazy), symmetry_(symmetry) {}

  absl::StatusOr<SearchResult> Search(const Task& task, const TerminationCondition& stop) override {
    TerminationCondition clock;
    SearchResult result;
    ROAR_ASSIGN_OR_RETURN(std::unique_ptr<Heuristic> h, MakeHeuristic(heuristic_, task));
    SuccessorGenerator successors(task);
    const StateSymmetries symmetries = FindSymmetries(task, symmetry_, &result.stats);
    StateRegistry registry(task.num_facts(), /*store_g=*/false);
    const size_t words = std::max<size_t>(registry.num_words(), 1);
    std::vector<uint64_t> state = InitialState(task, words), child(words);
    symmetries.Canonicalize(state.data());
    uint32_t id = registry.Insert(state.data()).first;
    auto finish = [&](SearchStatus status) {
      result.status = status;
      RecordRegistry(registry, &result.stats);
      result.stats.seconds = clock.ElapsedSeconds();
      return result;
    };
    std::vector<int> preferred, applicable;
    int64_t value = h->Evaluate(state.data(), &preferred);
    result.stats.evaluated = 1;
    result.stats.initial_h = value == Heuristic::kDeadEnd ? -1 : value;
    if (IsGoal(task, state.data())) return finish(SearchStatus::kSolved);
    if (value == Heuristic::kDeadEnd) return finish(SearchStatus::kUnsolvable);

    struct Entry {
      uint32_t parent;
      int op;  // -1: `parent` is the (eagerly evaluated) state itself
    };
    // FIFO buckets by key (h values are small integers): 8 bytes per entry.
    class Queue {
     public:
      bool empty() const { return size_ == 0; }
      size_t size() const { return size_; }
      void push(int64_t key, Entry e) {
        size_t k = static_cast<size_t>(key);
        if (k >= buckets_.size()) buckets_.resize(k + 1);
        buckets_[k].items.push_back(e);
        if (k < min_) min_ = k;
        ++size_;
      }
      // Removes the oldest entry with the smallest key.
      Entry pop() {
        while (buckets_[min_].head == buckets_[min_].items.size()) ++min_;
        return Take(buckets_[min_], 0);
      }
      // Removes a uniformly random entry (for epsilon-greedy selection).
      Entry pop_random(std::mt19937& rng) {
        size_t r = std::uniform_int_distribution<size_t>(0, size_ - 1)(rng);
        for (size_t k = min_;; ++k) {
          size_t n = buckets_[k].items.size() - buckets_[k].head;
          if (r < n) return Take(buckets_[k], r);
          r -= n;
        }
      }
      size_t bytes() const {
        size_t n = buckets_.capacity() * sizeof(Bucket);
        for (const Bucket& b : buckets_) n += b.items.capacity() * sizeof(Entry);
        return n;
      }

     private:
      struct Bucket {
        std::vector<Entry> items;
        size_t head = 0;
      };
      // Removes the entry `offset` places after the bucket's head.
      Entry Take(Bucket& b, size_t offset) {
        std::swap(b.items[b.head], b.items[b.head + offset]);
        Entry e = b.items[b.head++];
        if (b.head == b.items.size()) {
          b.items.clear();
          b.head = 0;
        }
        --size_;
        return e;
      }
      std::vector<Bucket> buckets_;
      size_t min_ = SIZE_MAX;
      size_t size_ = 0;
    };
    Queue queues[2];  // 0: every successor, 1: successors by helpful actions
    int64_t priority[2] = {0, 0};
    int64_t best = value;
    std::mt19937 rng(2026);  // fixed: runs are reproducible
    std::uniform_real_distribution<double> coin(0, 1);
    std::vector<uint32_t> is_preferred(task.operators.size(), 0);
    uint32_t stamp = 0;
    std::vector<int> child_preferred;
    std::vector<uint64_t> succ(words);
    bool interrupted = false;
    auto expand = [&](uint32_t parent, int64_t key) {
      ++result.stats.expanded;
      ++stamp;
      for (int op : preferred) is_preferred[op] = stamp;
      successors.Applicable(state.data(), &applicable);
      if (!symmetries.empty()) {
        // One of the operators whose successors are symmetric (preferred
        // ones are all kept: the heuristic named them).
        symmetries.Prepare(state.data());
        std::erase_if(applicable, [&](int op) {
          return is_preferred[op] != stamp && symmetries.IsRedundant(task.operators[op]);
        });
      }
      result.stats.generated += static_cast<int64_t>(applicable.size());
      if (lazy_) {
        for (int op : applicable) {
          queues[0].push(key, {parent, op});
          if (is_preferred[op] == stamp) queues[1].push(key, {parent, op});
        }
        return;
      }
      for (int op : applicable) {
        ApplyOperator(task, op, state.data(), words, succ.data());
        symmetries.Canonicalize(succ.data());
        auto [cid, fresh] = registry.Insert(succ.data());
        if (!fresh) continue;
        registry.set_parent(cid, parent);
        if ((result.stats.evaluated & 31) == 0 && stop.Check()) {
          interrupted = true;  // the main loop reports why
          return;
        }
        int64_t hv = h->Evaluate(succ.data(), nullptr);
        ++result.stats.evaluated;
        if (hv == Heuristic::kDeadEnd) continue;
        queues[0].push(hv, {cid, -1});
        if (is_preferred[op] == stamp) queues[1].push(hv, {cid, -1});
      }
    };
    closed_.assign(1, true);  // the initial state
    expand(id, value);
    for (;;) {
      if (interrupted || (result.stats.expanded & 127) == 0) {
        int64_t memory = static_cast<int64_t>(
            registry.allocated_bytes() + (queues[0].size() + queues[1].size()) * sizeof(Entry));
        if (auto why = stop.Check(result.stats.expanded, memory)) return finish(*why);
      }
      int q;
      if (queues[0].empty() && queues[1].empty()) return finish(SearchStatus::kUnsolvable);
      if (queues[1].empty()) {
        q = 0;
      } else if (queues[0].empty()) {
        q = 1;
      } else {
        q = priority[1] <= priority[0] ? 1 : 0;
      }
      // Epsilon-greedy: now and then a random open node instead of the best
      // one, which gets greedy search off long plateaus (Valenzano et al. 2014).
      Entry e = coin(rng) < kEpsilon ? queues[q].pop_random(rng) : queues[q].pop();
      ++priority[q];
      uint32_t sid = e.parent;
      if (e.op >= 0) {
        registry.Unpack(e.parent, child.data());
        ApplyOperator(task, e.op, child.data(), words, state.data());
        symmetries.Canonicalize(state.data());
        auto [id2, inserted] = registry.Insert(state.data());
        if (!inserted) continue;
        registry.set_parent(id2, e.parent);
        sid = id2;
      } else {
        // Eager: the entry is a stored state; skip the copy already expanded.
        if (closed_.size() <= sid) closed_.resize(sid + 1 + sid / 2, false);
        if (closed_[sid]) continue;
        closed_[sid] = true;
        registry.Unpack(sid, state.data());
      }
      if (IsGoal(task, state.data())) {
        ROAR_ASSIGN_OR_RETURN(
            result.plan, ExtractPlan(task, registry, successors, sid, &result.cost, &symmetries));
        return finish(SearchStatus::kSolved);
      }
      value = h->Evaluate(state.data(), &preferred);
      ++result.stats.evaluated;
      if (value == Heuristic::kDeadEnd) continue;
      if (value < best) {
        best = value;
        priority[1] -= 1000;
      }
      expand(sid, value);
    }
  }

 private:
  std::string heuristic_;
  bool lazy_;
  bool symmetry_;
  std::vector<bool> closed_;  // eager only: states already expanded
};

absl::StatusOr<std::unique_ptr<SearchEngine>> MakeGbfs(const SearchOptions& options) {
  return std::make_unique<GreedySearch>(options.heuristic.empty() ? "ff" : options.heuristic,
                                        /*lazy=*/true, options.symmetry);
}

absl::StatusOr<std::unique_ptr<SearchEngine>> MakeEagerGbfs(const SearchOptions& options) {
  return std::make_unique<GreedySearch>(options.heuristic.empty() ? "ff" : options.heuristic,
                                        /*lazy=*/false, options.symmetry);
}

const SearchRegistrar kGbfs(
    "gbfs-ff",
    "greedy best-first search, lazy evaluation, helpful-action queue, epsilon-greedy "
    "(default heuristic: ff)",
    &MakeGbfs);
const SearchRegistrar kEagerGbfs("gbfs-eager",
                                 "greedy best-first search, eager evaluation, helpful-action "
                                 "queue (default heuristic: ff)",
                                 &MakeEagerGbfs);

}  // namespace
}  // namespace roar::planner
