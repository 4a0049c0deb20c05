// The LM-cut heuristic (Helmert and Domshlak 2009): repeatedly finds a cut
// of operators that every relaxed plan must use (a disjunctive action
// landmark) through the h_max supporters, adds its cheapest cost and
// discounts it from the cut. Admissible; dominates h_max.
//
// Each operator's supporter is its precondition of highest h_max, ties to
// the one reached first in the exploration from the state (under the full
// costs): a rule of the h_max values and of an order fixed for the whole
// evaluation, so that after a cut the incremental h_max update (Fast
// Downward's), which recomputes only what the discount lowers, ends with the
// supporters a fresh exploration under the discounted costs would choose,
// and the same cuts. The cut search follows per-proposition lists of the
// operators each one supports; the operators crossing into the goal zone and
// the propositions of each zone are stamped with the cut's round, so that
// nothing is reset between cuts.
#include "lmcut_heuristic.h"

#include <algorithm>
#include <memory>
#include <span>

#include "relaxation.h"

namespace roar::planner {
namespace {

class LmCutHeuristic final : public Heuristic {
 public:
  LmCutHeuristic(const Task& task, LmCutUpdate update)
      : relaxed_(task, /*unit_cost=*/false), incremental_(update == LmCutUpdate::kIncremental) {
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
    order_.assign(num_props_, 0);
    zone_.assign(num_props_, 0);
    cost_.resize(ops_.size());
    supporter_.resize(ops_.size());
    op_hmax_.resize(ops_.size());
    first_supported_.resize(num_props_);
    next_supported_.resize(ops_.size());
    prev_supported_.resize(ops_.size());
    unsatisfied_.resize(ops_.size());
    crosses_.assign(ops_.size(), 0);
    cut_.resize(ops_.size());
    find_stack_.resize(num_props_);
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
    FirstExploration(queue, /*initial=*/true);
    if (hmax_[goal_] == kDeadEnd) return kDeadEnd;
    int64_t h = 0;
    while (hmax_[goal_] != 0) {
      if (++round_ > kMaxRound) {  // the stamps would wrap around: start afresh
        std::fill(crosses_.begin(), crosses_.end(), 0);
        std::fill(zone_.begin(), zone_.end(), 0);
        round_ = 1;
      }
      MarkGoalZone(goal_);
      FindCut();
      const std::span<const int> cut(cut_.data(), num_cut_);
      int64_t m = kDeadEnd;
      for (int o : cut) m = std::min(m, cost_[o]);
      // Cannot happen for a finite h_max > 0 (the supporters lead into the
      // goal zone through an operator of positive cost); never loop on it.
      if (cut.empty() || m <= 0) return h;
      h += m;
      for (int o : cut) cost_[o] -= m;
      if (incremental_) {
        UpdateExploration(queue);
      } else {
        FirstExploration(queue, /*initial=*/false);
      }
    }
    return h;
  }

  // The precondition of `o` with the highest h_max, the one reached first
  // of those tied.
  int Supporter(int o) const {
    const int* pre = pre_.data();
    const int64_t* hmax = hmax_.data();
    const int* order = order_.data();
    int best = pre[ops_[o].pre_begin];
    int64_t best_hmax = hmax[best];
    for (int i = ops_[o].pre_begin + 1, end = ops_[o].pre_end; i < end; ++i) {
      const int q = pre[i];
      const int64_t v = hmax[q];
      if (v > best_hmax || (v == best_hmax && order[q] < order[best])) {
        best = q;
        best_hmax = v;
      }
    }
    return best;
  }

  // h_max under the current costs, and every reached operator's supporter.
  template <typename Queue>
  void FirstExploration(Queue& queue, bool initial) {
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
    int reached = 0;
    while (!queue.empty()) {
      auto [c, p] = queue.pop();
      const auto cost = static_cast<int64_t>(c);
      if (cost > hmax_[p]) continue;
      if (initial) order_[p] = reached++;
      for (int i = pre_of_.begin[p], end = pre_of_.begin[p + 1]; i < end; ++i) {
        int o = pre_of_.items[i];
        if (--unsatisfied_[o] != 0) continue;
        // p is reached last, so its h_max (cost) is the operator's, but a
        // precondition reached before may tie with it.
        const int s = ops_[o].pre_end - ops_[o].pre_begin == 1 ? p : Supporter(o);
        supporter_[o] = s;
        op_hmax_[o] = cost;
        Link(o, s);
        int64_t v = cost + cost_[o];
        for (int k = ops_[o].eff_begin; k < ops_[o].eff_end; ++k) reach(eff_[k], v);
      }
    }
  }

  // After the cut's costs were lowered: lowers the h_max values the discount
  // lowers, from the cut's effects on, and chooses the supporter of every
  // operator whose supporter got cheaper anew. A precondition that is not the
  // supporter was at most as high and, lowered, is strictly below it, so
  // every other supporter stays the one the rule picks.
  template <typename Queue>
  void UpdateExploration(Queue& queue) {
    queue.clear();
    auto reach = [&](int p, int64_t v) {
      if (v < hmax_[p]) {
        hmax_[p] = v;
        queue.push(static_cast<uint64_t>(v), p);
      }
    };
    for (int i = 0; i < num_cut_; ++i) {
      const int o = cut_[i];
      const int64_t v = op_hmax_[o] + cost_[o];
      for (int k = ops_[o].eff_begin; k < ops_[o].eff_end; ++k) reach(eff_[k], v);
    }
    while (!queue.empty()) {
      auto [c, p] = queue.pop();
      const auto cost = static_cast<int64_t>(c);
      if (cost > hmax_[p]) continue;
      for (int i = pre_of_.begin[p], end = pre_of_.begin[p + 1]; i < end; ++i) {
        int o = pre_of_.items[i];
        if (supporter_[o] != p || op_hmax_[o] <= cost) continue;
        const int s = ops_[o].pre_end - ops_[o].pre_begin == 1 ? p : Supporter(o);
        if (s != p) {
          Unlink(o, p);
          supporter_[o] = s;
          Link(o, s);
        }
        const int64_t value = hmax_[s];
        if (value == op_hmax_[o]) continue;  // a precondition tied with p
        op_hmax_[o] = value;
        int64_t v = value + cost_[o];
        for (int k = ops_[o].eff_begin; k < ops_[o].eff_end; ++k) reach(eff_[k], v);
      }
    }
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
  void Unlink(int o, int p) {
    const int prev = prev_supported_[o], next = next_supported_[o];
    if (prev >= 0) {
      next_supported_[prev] = next;
    } else {
      first_supported_[p] = next;
    }
    if (next >= 0) prev_supported_[next] = prev;
  }

  // The goal zone: the goal and what reaches it through zero-cost operators' supporters.
  void MarkGoalZone(int goal) {
    const uint32_t in_goal_zone = 2 * round_;
    stack_.assign(1, goal);
    while (!stack_.empty()) {
      int p = stack_.back();
      stack_.pop_back();
      if (p < 0 || zone_[p] == in_goal_zone) continue;
      zone_[p] = in_goal_zone;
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
    // Each proposition is stacked at most once and each operator has one
    // supporter: plain arrays of those sizes, without capacity checks.
    int* stack = find_stack_.data();
    int* cut = cut_.data();
    int top = 0, num_cut = 0;
    // Every proposition met is reached; the goal zone's are 2 * round_.
    const uint32_t in_goal_zone = 2 * round_, before_goal_zone = 2 * round_ + 1;
    uint32_t* zone = zone_.data();
    auto start = [&](int p) {
      if (zone[p] >= in_goal_zone) return;
      zone[p] = before_goal_zone;
      stack[top++] = p;
    };
    start(init_);
    for (int p : true_props_) start(p);
    const int* eff = eff_.data();
    while (top > 0) {
      const int p = stack[--top];
      for (int o = first_supported_[p]; o >= 0; o = next_supported_[o]) {
        if (crosses_[o] == round_) {
          cut[num_cut++] = o;
          continue;
        }
        for (int k = ops_[o].eff_begin, end = ops_[o].eff_end; k < end; ++k) {
          const int e = eff[k];
          if (zone[e] < in_goal_zone) {
            zone[e] = before_goal_zone;
            stack[top++] = e;
          }
        }
      }
    }
    num_cut_ = num_cut;
  }

  RelaxedTask relaxed_;
  int init_ = 0, goal_ = 0, num_props_ = 0;
  std::vector<Op> ops_;
  std::vector<int64_t> base_cost_;
  std::vector<int> num_pre_;
  std::vector<int> pre_, eff_;
  Rows pre_of_, eff_of_;
  bool small_costs_ = true;
  bool incremental_ = true;
  // Per evaluation.
  std::vector<int> true_props_;
  std::vector<int64_t> hmax_;
  std::vector<int> order_;  // when the evaluation's first exploration reached each proposition
  std::vector<int64_t> cost_;
  std::vector<int> supporter_;
  std::vector<int64_t> op_hmax_;  // the h_max of each reached operator's supporter
  std::vector<int> first_supported_, next_supported_, prev_supported_;
  std::vector<int> unsatisfied_;
  std::vector<int> cut_;  // the first num_cut_
  int num_cut_ = 0;
  std::vector<int> find_stack_;
  std::vector<int> stack_;
  // Per cut, stamped with round_: the operators with an effect in the goal
  // zone (== round_), and the propositions in the goal zone (== 2 * round_)
  // or met before it on the way from the state (== 2 * round_ + 1).
  static constexpr uint32_t kMaxRound = (UINT32_MAX - 1) / 2;
  std::vector<uint32_t> crosses_;
  std::vector<uint32_t> zone_;
  uint32_t round_ = 0;
  RadixHeap heap_;
  BucketQueue buckets_;
};

std::unique_ptr<Heuristic> MakeIncrementalLmCut(const Task& task) {
  return MakeLmCut(task, LmCutUpdate::kIncremental);
}

const HeuristicRegistrar kRegistered("lmcut", "LM-cut landmarks (admissible, dominates hmax)",
                                     &MakeIncrementalLmCut);

}  // namespace

std::unique_ptr<Heuristic> MakeLmCut(const Task& task, LmCutUpdate update) {
  return std::make_unique<LmCutHeuristic>(task, update);
}
}  // namespace roar::planner
