// The LM-cut heuristic (Helmert and Domshlak 2009): repeatedly finds a cut
// of operators that every relaxed plan must use (a disjunctive action
// landmark) through the h_max supporters, adds its cheapest cost and
// discounts it from the cut. Admissible; dominates h_max.
#include <algorithm>
#include <memory>

#include "relaxation.h"

namespace roar::robot::pddl {
namespace {

class LmCutHeuristic final : public Heuristic {
 public:
  explicit LmCutHeuristic(const Task& task) : relaxed_(task, /*unit_cost=*/false) {
    const int p = relaxed_.num_props();
    init_ = p;  // the precondition of operators that have none
    goal_ = p + 1;
    num_props_ = p + 2;
    const auto& rops = relaxed_.ops();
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
      op.base_cost = r.cost;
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
    pre_of_ = BuildRows(true);
    eff_of_ = BuildRows(false);
    hmax_.resize(num_props_);
    status_.resize(num_props_);
    cost_.resize(ops_.size());
    supporter_.resize(ops_.size());
    unsatisfied_.resize(ops_.size());
  }

  int64_t Evaluate(StateBits state, std::vector<int>* preferred) override {
    if (preferred) preferred->clear();
    for (size_t o = 0; o < ops_.size(); ++o) cost_[o] = ops_[o].base_cost;
    relaxed_.TrueProps(state, &true_props_);
    int64_t h = 0;
    for (;;) {
      HMax();
      if (hmax_[goal_] == kDeadEnd) return kDeadEnd;
      if (hmax_[goal_] == 0) return h;
      MarkGoalZone();
      FindCut();
      int64_t m = kDeadEnd;
      for (int o : cut_) m = std::min(m, cost_[o]);
      // Cannot happen for a finite h_max > 0 (the supporters lead into the
      // goal zone through an operator of positive cost); never loop on it.
      if (cut_.empty() || m <= 0) return h;
      h += m;
      for (int o : cut_) cost_[o] -= m;
    }
  }
  bool admissible() const override { return true; }

 private:
  struct Op {
    int pre_begin = 0, pre_end = 0, eff_begin = 0, eff_end = 0;
    int64_t base_cost = 0;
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

  // h_max under the current costs; each fired operator's supporter is its
  // precondition with the highest h_max (the last one reached).
  void HMax() {
    std::fill(hmax_.begin(), hmax_.end(), kDeadEnd);
    std::fill(supporter_.begin(), supporter_.end(), -1);
    for (size_t o = 0; o < ops_.size(); ++o) unsatisfied_[o] = ops_[o].pre_end - ops_[o].pre_begin;
    heap_.clear();
    auto reach = [&](int p, int64_t v) {
      if (v < hmax_[p]) {
        hmax_[p] = v;
        heap_.push(static_cast<uint64_t>(v), p);
      }
    };
    for (int p : true_props_) reach(p, 0);
    reach(init_, 0);
    while (!heap_.empty()) {
      auto [c, p] = heap_.pop();
      if (static_cast<int64_t>(c) > hmax_[p]) continue;
      for (int i = pre_of_.begin[p]; i < pre_of_.begin[p + 1]; ++i) {
        int o = pre_of_.items[i];
        if (--unsatisfied_[o] != 0) continue;
        supporter_[o] = p;
        int64_t v = static_cast<int64_t>(c) + cost_[o];
        for (int k = ops_[o].eff_begin; k < ops_[o].eff_end; ++k) reach(eff_[k], v);
      }
    }
  }

  // The goal zone: the goal and what reaches it through zero-cost operators' supporters.
  void MarkGoalZone() {
    for (int p = 0; p < num_props_; ++p) status_[p] = hmax_[p] == kDeadEnd ? kUnreached : kReached;
    stack_.assign(1, goal_);
    while (!stack_.empty()) {
      int p = stack_.back();
      stack_.pop_back();
      if (p < 0 || status_[p] == kGoalZone) continue;
      status_[p] = kGoalZone;
      for (int i = eff_of_.begin[p]; i < eff_of_.begin[p + 1]; ++i) {
        int o = eff_of_.items[i];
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
      for (int i = pre_of_.begin[p]; i < pre_of_.begin[p + 1]; ++i) {
        int o = pre_of_.items[i];
        if (supporter_[o] != p) continue;
        bool crosses = false;
        for (int k = ops_[o].eff_begin; k < ops_[o].eff_end && !crosses; ++k) {
          crosses = status_[eff_[k]] == kGoalZone;
        }
        if (crosses) {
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
  std::vector<int> pre_, eff_;
  Rows pre_of_, eff_of_;
  // Per evaluation.
  std::vector<int> true_props_;
  std::vector<int64_t> hmax_;
  std::vector<uint8_t> status_;
  std::vector<int64_t> cost_;
  std::vector<int> supporter_;
  std::vector<int> unsatisfied_;
  std::vector<int> cut_;
  std::vector<int> stack_;
  RadixHeap heap_;
};

std::unique_ptr<Heuristic> MakeLmCut(const Task& task) {
  return std::make_unique<LmCutHeuristic>(task);
}

const HeuristicRegistrar kRegistered("lmcut", "LM-cut landmarks (admissible, dominates hmax)",
                                     &MakeLmCut);

}  // namespace
}  // namespace roar::robot::pddl
