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
#include <queue>

#include "roar/common/status.h"
#include "search_common.h"

namespace roar::robot::pddl {
namespace {

class LazyGreedySearch final : public SearchEngine {
 public:
  explicit LazyGreedySearch(std::string heuristic) : heuristic_(std::move(heuristic)) {}

  absl::StatusOr<SearchResult> Search(const Task& task, const TerminationCondition& stop) override {
    TerminationCondition clock;
    SearchResult result;
    ROAR_ASSIGN_OR_RETURN(std::unique_ptr<Heuristic> h, MakeHeuristic(heuristic_, task));
    SuccessorGenerator successors(task);
    StateRegistry registry(task.num_facts(), /*store_g=*/false);
    const size_t words = std::max<size_t>(registry.num_words(), 1);
    std::vector<uint64_t> state = InitialState(task, words), child(words);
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
      int64_t key;
      uint64_t seq;
      uint32_t parent;
      int op;
      bool operator>(const Entry& o) const { return key != o.key ? key > o.key : seq > o.seq; }
    };
    using Queue = std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>>;
    Queue queues[2];  // 0: every successor, 1: successors by helpful actions
    int64_t priority[2] = {0, 0};
    uint64_t seq = 0;
    int64_t best = value;
    std::vector<uint32_t> is_preferred(task.operators.size(), 0);
    uint32_t stamp = 0;
    auto expand = [&](uint32_t parent, int64_t key) {
      ++result.stats.expanded;
      ++stamp;
      for (int op : preferred) is_preferred[op] = stamp;
      successors.Applicable(state.data(), &applicable);
      for (int op : applicable) {
        queues[0].push({key, seq++, parent, op});
        if (is_preferred[op] == stamp) queues[1].push({key, seq++, parent, op});
      }
      result.stats.generated += static_cast<int64_t>(applicable.size());
    };
    expand(id, value);
    for (;;) {
      if ((result.stats.expanded & 127) == 0) {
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
      Entry e = queues[q].top();
      queues[q].pop();
      ++priority[q];
      registry.Unpack(e.parent, child.data());
      ApplyOperator(task, e.op, child.data(), words, state.data());
      auto [sid, inserted] = registry.Insert(state.data());
      if (!inserted) continue;
      registry.set_parent(sid, e.parent);
      if (IsGoal(task, state.data())) {
        result.plan = ExtractPlan(task, registry, successors, sid, &result.cost);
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
};

absl::StatusOr<std::unique_ptr<SearchEngine>> MakeGbfs(const SearchOptions& options) {
  return std::make_unique<LazyGreedySearch>(options.heuristic.empty() ? "ff" : options.heuristic);
}

const SearchRegistrar kGbfs("gbfs-ff",
                            "greedy best-first search, lazy evaluation, helpful-action queue "
                            "(default heuristic: ff)",
                            &MakeGbfs);

}  // namespace
}  // namespace roar::robot::pddl
