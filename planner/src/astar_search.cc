// A* with an admissible heuristic ("astar"): optimal plans. Ties on f go to
// the lower h, then to the newer state. Cheaper paths to known states are
// taken up again (reopening), so inconsistent admissible heuristics stay
// optimal.
#include <memory>
#include <queue>

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"
#include "search_common.h"

namespace roar::planner {
namespace {

constexpr int32_t kDeadState = INT32_MIN;

class AstarSearch final : public SearchEngine {
 public:
  AstarSearch(std::string heuristic, bool symmetry)
      : heuristic_(std::move(heuristic)), symmetry_(symmetry) {}

  absl::StatusOr<SearchResult> Search(const Task& task, const TerminationCondition& stop) override {
    TerminationCondition clock;
    SearchResult result;
    ROAR_ASSIGN_OR_RETURN(std::unique_ptr<Heuristic> h, MakeHeuristic(heuristic_, task));
    if (!h->admissible()) {
      return absl::InvalidArgumentError(
          absl::StrCat("A* needs an admissible heuristic; '", heuristic_, "' is not"));
    }
    SuccessorGenerator successors(task);
    const StateSymmetries symmetries = FindSymmetries(task, symmetry_, &result.stats);
    StateRegistry registry(task.num_facts(), /*store_g=*/true);
    const size_t words = std::max<size_t>(registry.num_words(), 1);
    std::vector<uint64_t> state = InitialState(task, words), child(words);
    auto finish = [&](SearchStatus status) {
      result.status = status;
      RecordRegistry(registry, &result.stats);
      result.stats.seconds = clock.ElapsedSeconds();
      return result;
    };
    symmetries.Canonicalize(state.data());
    uint32_t init = registry.Insert(state.data()).first;
    int64_t h0 = h->Evaluate(state.data(), nullptr);
    result.stats.evaluated = 1;
    result.stats.initial_h = h0 == Heuristic::kDeadEnd ? -1 : h0;
    if (h0 == Heuristic::kDeadEnd) return finish(SearchStatus::kUnsolvable);
    registry.set_g(init, 0);

    struct Entry {
      int64_t f, h;
      uint64_t seq;
      uint32_t id;
      int32_t g;
      bool operator>(const Entry& o) const {
        if (f != o.f) return f > o.f;
        if (h != o.h) return h > o.h;
        return seq < o.seq;
      }
    };
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
    uint64_t seq = 0;
    open.push({h0, h0, seq++, init, 0});
    std::vector<int> applicable;
    while (!open.empty()) {
      if ((result.stats.expanded & 127) == 0) {
        int64_t memory =
            static_cast<int64_t>(registry.allocated_bytes() + open.size() * sizeof(Entry));
        if (auto why = stop.Check(result.stats.expanded, memory)) return finish(*why);
      }
      Entry e = open.top();
      open.pop();
      if (e.g > registry.g(e.id)) continue;  // a cheaper path was found since
      registry.Unpack(e.id, state.data());
      if (IsGoal(task, state.data())) {
        ROAR_ASSIGN_OR_RETURN(
            result.plan, ExtractPlan(task, registry, successors, e.id, &result.cost, &symmetries));
        result.stats.proved_optimal = true;
        return finish(SearchStatus::kSolved);
      }
      ++result.stats.expanded;
      successors.Applicable(state.data(), &applicable);
      if (!symmetries.empty()) {
        // One of the operators whose successors are symmetric.
        symmetries.Prepare(state.data());
        std::erase_if(applicable,
                      [&](int op) { return symmetries.IsRedundant(task.operators[op]); });
      }
      result.stats.generated += static_cast<int64_t>(applicable.size());
      for (int op : applicable) {
        int64_t g2 = e.g + task.operators[op].cost;
        if (g2 >= INT32_MAX) return absl::OutOfRangeError("plan cost exceeds 2^31");
        ApplyOperator(task, op, state.data(), words, child.data());
        symmetries.Canonicalize(child.data());
        auto [sid, inserted] = registry.Insert(child.data());
        if (!inserted) {
          int32_t old = registry.g(sid);
          if (old == kDeadState || g2 >= old) continue;
          ++result.stats.reopened;
        }
        // Evaluations can be slow (LM-cut on large tasks): the limits are
        // checked between them too, not only between expansions.
        if ((result.stats.evaluated & 31) == 0) {
          int64_t memory =
              static_cast<int64_t>(registry.allocated_bytes() + open.size() * sizeof(Entry));
          if (auto why = stop.Check(result.stats.expanded, memory)) return finish(*why);
        }
        int64_t hv = h->Evaluate(child.data(), nullptr);
        ++result.stats.evaluated;
        if (hv == Heuristic::kDeadEnd) {
          registry.set_g(sid, kDeadState);
          continue;
        }
        registry.set_g(sid, static_cast<int32_t>(g2));
        registry.set_parent(sid, e.id);
        open.push({g2 + hv, hv, seq++, sid, static_cast<int32_t>(g2)});
      }
    }
    return finish(SearchStatus::kUnsolvable);
  }

 private:
  std::string heuristic_;
  bool symmetry_;
};

absl::StatusOr<std::unique_ptr<SearchEngine>> MakeAstar(const SearchOptions& options) {
  return std::make_unique<AstarSearch>(options.heuristic.empty() ? "lmcut" : options.heuristic,
                                       options.symmetry);
}

const SearchRegistrar kAstar("astar", "A* for optimal plans (default heuristic: lmcut)",
                             &MakeAstar);

}  // namespace
}  // namespace roar::planner
