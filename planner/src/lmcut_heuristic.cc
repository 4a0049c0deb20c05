// The LM-cut heuristic (Helmert and Domshlak 2009): repeatedly finds a cut
// of operators that every relaxed plan must use (a disjunctive action
// landmark) through the h_max supporters, adds its cheapest cost and
// discounts it from the cut. Admissible; dominates h_max.
//
// Each cut comes from a fresh h_max exploration under the discounted costs;
// the cut search follows per-proposition lists of the operators each one
// supports, and the operators crossing into the goal zone are marked while
// it is built.
#include <algorithm>
#include <memory>

#include "relaxation.h"

namespace roar::planner {
namespace {

class LmCutHeuristic final : public Heuristic {
 public:
  explicit LmCutHeuristic(const Task& task) : relaxed_(task, /*unit_cost=*/false) {
    const int p = relaxed_.num_props();
    init_ = p;  // the precondition of operators that have none
    goal_ = p + 1;
    num_props_ = p + 2;
    const auto& rops = relaxed_.ops();
    int64_t max_cost = 0;
    for (const auto& r : rops) {
      Op op;
      op.pre_begin = static_cast<int>(pre_.size());
      if (r.pre_begin == r.pre_end) pre_.push_back(init_);
      pre_.insert(pre_.end(), relaxed_.pre().begin() + r.pre_begin,
                  relaxed_.pre().begin() + r.pre_end);
      op.pre_end = static_cast<int>(pre_.size());
      op.eff_begin = static_cast<int>(eff_.size());
      eff_.insert(eff_.end(), relaxed_.eff().begin() + r.eff_begin,
                  relaxed_.eff().begin() + r.eff_end);
      op.eff_end = static_cast<int>(eff_.size());
      base_cost_.push_back(r.cost);
      max_cost = std::max(max_cost, r.cost);
      ops_.push_back(op);
    }
    // The goal operator: all goal propositions give the goal proposition.
    Op g;
    g.pre_begin = static_cast<int>(pre_.size());
    if (relaxed_.goal().empty()) pre_.push_back(init_);
    pre_.insert(pre_.end(), relaxed_.goal().begin(), relaxed_.goal().end());
    g.pre_end = static_cast<int>(pre_.size());
    g.eff_begin = static_cast<int>(eff_.size());
    eff_.push_back(goal_);
    g.eff_end = static_cast<int>(eff_.size());
    ops_.push_back(g);
    base_cost_.push_back(0);
    for (const Op& o : ops_) num_pre_.push_back(o.pre_end - o.pre_begin);
    pre_of_ = BuildRows(true);
    eff_of_ = BuildRows(false);
    hmax_.resize(num_props_);
    status_.resize(num_props_);
    cost_.resize(ops_.size());
    supporter_.resize(ops_.size());
    first_supported_.resize(num_props_);
    next_supported_.resize(ops_.size());
    prev_supported_.resize(ops_.size());
    unsatisfied_.resize(ops_.size());
    crosses_.assign(ops_.size(), 0);
    // h_max values stay below (number of operators) * (largest cost): with
    // small costs a bucket queue, otherwise a radix heap.
    small_costs_ = max_cost <= 64;
  }

  int64_t Evaluate(StateBits state, std::vector<int>* preferred) override {
    return small_costs_ ? EvaluateWith(buckets_, state, preferred)
                        : EvaluateWith(heap_, state, preferred);
  }
  bool admissible() const override { return true; }

 private:
  struct Op {
    int pre_begin = 0, pre_end = 0, eff_begin = 0, eff_end = 0;
  };
  // Status of a proposition in the cut computation.
  enum : uint8_t { kUnreached, kReached, kGoalZone, kBeforeGoalZone };

  // Proposition -> operators that have it as precondition (or effect).
  struct Rows {
    std::vector<int> begin, items;
  };
  Rows BuildRows(bool preconditions) const {
    Rows r;
    r.begin.assign(num_props_ + 1, 0);
    auto range = [&](const Op& o) {
      return preconditions ? std::pair{o.pre_begin, o.pre_end} : std::pair{o.eff_begin, o.eff_end};
    };
    const auto& list = preconditions ? pre_ : eff_;
    for (const Op& o : ops_) {
      auto [b, e] = range(o);
      for (int i = b; i < e; ++i) ++r.begin[list[i] + 1];
    }
    for (int p = 0; p < num_props_; ++p) r.begin[p + 1] += r.begin[p];
    r.items.resize(r.begin.back());
    std::vector<int> fill(r.begin.begin(), r.begin.end() - 1);
    for (size_t o = 0; o < ops_.size(); ++o) {
      auto [b, e] = range(ops_[o]);
      for (int i = b; i < e; ++i) r.items[fill[list[i]]++] = static_cast<int>(o);
    }
    return r;
  }

  template <typename Queue>
  int64_t EvaluateWith(Queue& queue, StateBits state, std::vector<int>* preferred) {
    if (preferred) preferred->clear();
    std::copy(base_cost_.begin(), base_cost_.end(), cost_.begin());
    relaxed_.TrueProps(state, &true_props_);
    FirstExploration(queue);
    if (hmax_[goal_] == kDeadEnd) return kDeadEnd;
    ResetStatus();
    int64_t h = 0;
    while (hmax_[goal_] != 0) {
      if (++round_ == 0) {  // the stamps wrapped around: start afresh
        std::fill(crosses_.begin(), crosses_.end(), 0);
        round_ = 1;
      }
      MarkGoalZone(goal_);
      FindCut();
      int64_t m = kDeadEnd;
      for (int o : cut_) m = std::min(m, cost_[o]);
      // Cannot happen for a finite h_max > 0 (the supporters lead into the
      // goal zone through an operator of positive cost); never loop on it.
      if (cut_.empty() || m <= 0) return h;
      h += m;
      for (int o : cut_) cost_[o] -= m;
      // A full exploration per cut: an incremental update (Fast Downward's)
      // keeps supporters whose ties a fresh exploration breaks otherwise, and
      // that made the heuristic much weaker on visit-all.
      FirstExploration(queue);
      ResetStatus();
    }
    return h;
  }

  // h_max under the current costs; each operator's supporter is its
  // precondition with the highest h_max (the last one reached).
  template <typename Queue>
  void FirstExploration(Queue& queue) {
    std::fill(hmax_.begin(), hmax_.end(), kDeadEnd);
    std::fill(supporter_.begin(), supporter_.end(), -1);
    std::fill(first_supported_.begin(), first_supported_.end(), -1);
    std::copy(num_pre_.begin(), num_pre_.end(), unsatisfied_.begin());
    queue.clear();
    auto reach = [&](int p, int64_t v) {
      if (v < hmax_[p]) {
        hmax_[p] = v;
        queue.push(static_cast<uint64_t>(v), p);
      }
    };
    for (int p : true_props_) reach(p, 0);
    reach(init_, 0);
    while (!queue.empty()) {
      auto [c, p] = queue.pop();
      const auto cost = static_cast<int64_t>(c);
      if (cost > hmax_[p]) continue;
      for (int i = pre_of_.begin[p], end = pre_of_.begin[p + 1]; i < end; ++i) {
        int o = pre_of_.items[i];
        if (--unsatisfied_[o] != 0) continue;
        supporter_[o] = p;
        Link(o, p);
        int64_t v = cost + cost_[o];
        for (int k = ops_[o].eff_begin; k < ops_[o].eff_end; ++k) reach(eff_[k], v);
      }
    }
  }

  void ResetStatus() {
    for (int p = 0; p < num_props_; ++p) status_[p] = hmax_[p] == kDeadEnd ? kUnreached : kReached;
  }

  // The operators whose supporter is p form a doubly linked list, so that
  // the cut search follows supporters without scanning every operator
  // that merely needs p.
  void Link(int o, int p) {
    prev_supported_[o] = -1;
    next_supported_[o] = first_supported_[p];
    if (first_supported_[p] >= 0) prev_supported_[first_supported_[p]] = o;
    first_supported_[p] = o;
  }

  // The goal zone: the goal and what reaches it through zero-cost operators' supporters.
  void MarkGoalZone(int goal) {
    stack_.assign(1, goal);
    while (!stack_.empty()) {
      int p = stack_.back();
      stack_.pop_back();
      if (p < 0 || status_[p] == kGoalZone) continue;
      status_[p] = kGoalZone;
      for (int i = eff_of_.begin[p]; i < eff_of_.begin[p + 1]; ++i) {
        int o = eff_of_.items[i];
        // Every operator with an effect in the goal zone crosses into it.
        crosses_[o] = round_;
        if (cost_[o] == 0) stack_.push_back(supporter_[o]);
      }
    }
  }

  // From the state, along supporters, up to the goal zone: the operators
  // that cross into it form the cut.
  void FindCut() {
    cut_.clear();
    stack_.clear();
    auto start = [&](int p) {
      if (status_[p] == kBeforeGoalZone || status_[p] == kGoalZone) return;
      status_[p] = kBeforeGoalZone;
      stack_.push_back(p);
    };
    start(init_);
    for (int p : true_props_) start(p);
    while (!stack_.empty()) {
      int p = stack_.back();
      stack_.pop_back();
      for (int o = first_supported_[p]; o >= 0; o = next_supported_[o]) {
        if (crosses_[o] == round_) {
          cut_.push_back(o);
          continue;
        }
        for (int k = ops_[o].eff_begin; k < ops_[o].eff_end; ++k) {
          int e = eff_[k];
          if (status_[e] == kReached) {
            status_[e] = kBeforeGoalZone;
            stack_.push_back(e);
          }
        }
      }
    }
  }

  RelaxedTask relaxed_;
  int init_ = 0, goal_ = 0, num_props_ = 0;
  std::vector<Op> ops_;
  std::vector<int64_t> base_cost_;
  std::vector<int> num_pre_;
  std::vector<int> pre_, eff_;
  Rows pre_of_, eff_of_;
  bool small_costs_ = true;
  // Per evaluation.
  std::vector<int> true_props_;
  std::vector<int64_t> hmax_;
  std::vector<uint8_t> status_;
  std::vector<int64_t> cost_;
  std::vector<int> supporter_;
  std::vector<int> first_supported_, next_supported_, prev_supported_;
  std::vector<int> unsatisfied_;
  std::vector<int> cut_;
  std::vector<int> stack_;
  std::vector<uint32_t> crosses_;  // == round_: an effect is in the goal zone
  uint32_t round_ = 0;
  RadixHeap heap_;
  BucketQueue buckets_;
};

std::unique_ptr<Heuristic> MakeLmCut(const Task& task) {
  return std::make_unique<LmCutHeuristic>(task);
}

const HeuristicRegistrar kRegistered("lmcut", "LM-cut landmarks (admissible, dominates hmax)",
                                     &MakeLmCut);

}  // namespace
}  // namespace roar::planner
