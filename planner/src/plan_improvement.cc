// Action elimination and plan neighbourhood graph search.
#include "plan_improvement.h"

#include <algorithm>
#include <functional>
#include <optional>
#include <queue>
#include <utility>

#include "state_registry.h"

namespace roar::planner {
namespace {

int64_t PlanCost(const Task& task, const std::vector<int>& plan) {
  int64_t c = 0;
  for (int op : plan) c += task.operators[op].cost;
  return c;
}

// The states a plan passes through, the initial one first.
std::vector<std::vector<uint64_t>> PlanStates(const Task& task, const std::vector<int>& plan,
                                              size_t words) {
  std::vector<std::vector<uint64_t>> states;
  states.reserve(plan.size() + 1);
  states.push_back(InitialState(task, words));
  for (int op : plan) {
    std::vector<uint64_t> next(words);
    ApplyOperator(task, op, states.back().data(), words, next.data());
    states.push_back(std::move(next));
  }
  return states;
}

class Improver {
 public:
  Improver(const Task& task, const SuccessorGenerator& successors, const TerminationCondition& stop,
           const TerminationCondition& clock, const PlanImprovementLimits& limits,
           PlanImprovementStatistics* stats)
      : task_(task),
        successors_(successors),
        stop_(stop),
        clock_(clock),
        limits_(limits),
        stats_(stats),
        words_(std::max<size_t>((task.num_facts() + 63) / 64, 1)) {}

  // `stored`: the states of the neighbourhood being built.
  bool OutOfTime(int64_t memory, int64_t stored = 0) const {
    return clock_.ElapsedSeconds() > limits_.give_up_at ||
           stop_.Check(limits_.expansions_before + stats_->states + stored, memory).has_value();
  }

  // Drops actions while the plan still reaches the goal and gets no
  // costlier (shorter at equal cost, for zero-cost actions). Returns whether
  // anything was dropped.
  bool Eliminate(std::vector<int>* plan) {
    bool any = false;
    std::vector<std::vector<uint64_t>> states = PlanStates(task_, *plan, words_);
    std::vector<uint64_t> cur(words_), next(words_);
    for (size_t i = 0; i < plan->size();) {
      if (OutOfTime(0)) break;
      cur = states[i];
      std::vector<int> kept(plan->begin(), plan->begin() + static_cast<std::ptrdiff_t>(i));
      for (size_t j = i + 1; j < plan->size(); ++j) {
        int op = (*plan)[j];
        if (!IsApplicable(task_, op, cur.data())) continue;
        ApplyOperator(task_, op, cur.data(), words_, next.data());
        cur.swap(next);
        kept.push_back(op);
      }
      const int64_t before = PlanCost(task_, *plan), after = PlanCost(task_, kept);
      if (IsGoal(task_, cur.data()) && after <= before) {
        *plan = std::move(kept);
        states = PlanStates(task_, *plan, words_);
        any = true;
        if (after < before) ++stats_->eliminations;
        continue;  // the action now at i is another one: try it too
      }
      ++i;
    }
    return any;
  }

  // One PNGS round at distance d. Returns a cheaper plan than `plan` if the
  // neighbourhood holds one (nullopt otherwise); sets *whole when the
  // neighbourhood is every reachable state (the result is then optimal) and
  // *capped when it outgrew the limit.
  std::optional<std::vector<int>> Neighbourhood(const std::vector<int>& plan, int d, bool* whole,
                                                bool* capped) {
    *whole = false;
    *capped = false;
    StateRegistry graph(task_.num_facts(), /*store_g=*/false);
    std::vector<uint32_t> frontier, next;
    for (const auto& s : PlanStates(task_, plan, words_)) {
      auto [id, fresh] = graph.Insert(s.data());
      if (fresh) frontier.push_back(id);
    }
    std::vector<uint64_t> state(words_), child(words_);
    std::vector<int> applicable;
    int depth = 0;
    int64_t processed = 0;
    for (; depth < d && !frontier.empty() && !*capped; ++depth) {
      next.clear();
      for (uint32_t id : frontier) {
        ++processed;
        graph.Unpack(id, state.data());
        successors_.Applicable(state.data(), &applicable);
        for (int op : applicable) {
          ApplyOperator(task_, op, state.data(), words_, child.data());
          auto [cid, fresh] = graph.Insert(child.data());
          if (fresh) next.push_back(cid);
        }
        if (static_cast<int64_t>(graph.size()) > limits_.max_states ||
            ((processed & 255) == 0 && OutOfTime(static_cast<int64_t>(graph.allocated_bytes()),
                                                 static_cast<int64_t>(graph.size())))) {
          *capped = true;
          break;
        }
      }
      frontier.swap(next);
    }
    *whole = frontier.empty() && !*capped;
    stats_->states += static_cast<int64_t>(graph.size());
    stats_->max_distance = std::max(stats_->max_distance, depth);

    // Dijkstra from the initial state (id 0) over the stored states.
    const size_t n = graph.size();
    std::vector<int64_t> dist(n, INT64_MAX);
    std::vector<std::pair<uint32_t, int>> parent(n, {StateRegistry::kNone, -1});
    using Item = std::pair<int64_t, uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
    dist[0] = 0;
    open.push({0, 0});
    const int64_t bound = PlanCost(task_, plan);
    for (int64_t pops = 1; !open.empty(); ++pops) {
      // The graph, and per state its distance and parent link.
      if ((pops & 4095) == 0 &&
          OutOfTime(static_cast<int64_t>(graph.allocated_bytes() + n * (8 + 8)))) {
        *whole = false;
        *capped = true;
        return std::nullopt;
      }
      auto [g, id] = open.top();
      open.pop();
      if (g != dist[id]) continue;
      if (g >= bound) break;  // nothing cheaper is left
      graph.Unpack(id, state.data());
      if (IsGoal(task_, state.data())) {
        std::vector<int> better;
        for (uint32_t s = id; parent[s].first != StateRegistry::kNone; s = parent[s].first) {
          better.push_back(parent[s].second);
        }
        std::reverse(better.begin(), better.end());
        return std::optional<std::vector<int>>(std::move(better));
      }
      successors_.Applicable(state.data(), &applicable);
      for (int op : applicable) {
        ApplyOperator(task_, op, state.data(), words_, child.data());
        uint32_t cid = graph.Find(child.data());
        if (cid == StateRegistry::kNone) continue;
        int64_t g2 = g + task_.operators[op].cost;
        if (g2 < dist[cid]) {
          dist[cid] = g2;
          parent[cid] = {id, op};
          open.push({g2, cid});
        }
      }
    }
    return std::nullopt;
  }

 private:
  const Task& task_;
  const SuccessorGenerator& successors_;
  const TerminationCondition& stop_;
  const TerminationCondition& clock_;
  const PlanImprovementLimits& limits_;
  PlanImprovementStatistics* stats_;
  size_t words_;
};

}  // namespace

std::vector<int> ImprovePlan(const Task& task, const SuccessorGenerator& successors,
                             std::vector<int> plan, const TerminationCondition& stop,
                             const TerminationCondition& clock, const PlanImprovementLimits& limits,
                             int64_t* cost, PlanImprovementStatistics* stats) {
  Improver improver(task, successors, stop, clock, limits, stats);
  improver.Eliminate(&plan);
  for (int d = 1; !improver.OutOfTime(0);) {
    bool whole = false, capped = false;
    std::optional<std::vector<int>> better = improver.Neighbourhood(plan, d, &whole, &capped);
    if (better.has_value()) {
      plan = std::move(*better);
      ++stats->neighbourhoods;
      improver.Eliminate(&plan);
      continue;  // the same distance around the new plan
    }
    if (whole) stats->proved_optimal = true;
    if (whole || capped) break;
    d *= 2;
  }
  *cost = PlanCost(task, plan);
  return plan;
}

}  // namespace roar::planner
