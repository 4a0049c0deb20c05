// Delete relaxation: relaxed operators, h_add/h_max propagation and FF
// relaxed plan extraction.
#include "relaxation.h"

#include <algorithm>

namespace roar::planner {

void RadixHeap::clear() {
  for (auto& b : buckets_) b.clear();
  last_ = 0;
  size_ = 0;
}

int RadixHeap::Bucket(uint64_t key, uint64_t last) {
  return key == last ? 0 : 64 - __builtin_clzll(key ^ last);
}

void RadixHeap::push(uint64_t key, int value) {
  buckets_[Bucket(key, last_)].push_back({key, value});
  ++size_;
}

std::pair<uint64_t, int> RadixHeap::pop() {
  if (buckets_[0].empty()) {
    int i = 1;
    while (buckets_[i].empty()) ++i;
    uint64_t m = buckets_[i][0].first;
    for (const auto& e : buckets_[i]) m = std::min(m, e.first);
    last_ = m;
    for (const auto& e : buckets_[i]) buckets_[Bucket(e.first, last_)].push_back(e);
    buckets_[i].clear();
  }
  auto e = buckets_[0].back();
  buckets_[0].pop_back();
  --size_;
  return e;
}

void BucketQueue::clear() {
  // A queue popped empty has nothing left to clear.
  if (size_ != 0) {
    for (size_t k = current_; k < buckets_.size(); ++k) buckets_[k].clear();
  }
  current_ = 0;
  size_ = 0;
}

RelaxedTask::RelaxedTask(const Task& task, bool unit_cost) : task_(task) {
  const int f = task.num_facts();
  neg_prop_.assign(f, -1);
  auto need_negation = [&](const std::vector<int>& facts) {
    for (int x : facts) {
      if (neg_prop_[x] < 0) {
        neg_prop_[x] = f + static_cast<int>(negated_facts_.size());
        negated_facts_.push_back(x);
      }
    }
  };
  for (const GroundOperator& o : task.operators) {
    need_negation(o.pre_neg);
    for (const GroundConditionalEffect& e : o.conditional) need_negation(e.pre_neg);
  }
  need_negation(task.goal_neg);
  num_props_ = f + static_cast<int>(negated_facts_.size());

  std::vector<int> pre, eff;
  auto add_op = [&](int op, int64_t cost) {
    if (eff.empty()) return;
    std::sort(pre.begin(), pre.end());
    pre.erase(std::unique(pre.begin(), pre.end()), pre.end());
    RelaxedOp r{op, cost, static_cast<int>(pre_.size()), 0, 0, 0};
    pre_.insert(pre_.end(), pre.begin(), pre.end());
    r.pre_end = static_cast<int>(pre_.size());
    r.eff_begin = static_cast<int>(eff_.size());
    eff_.insert(eff_.end(), eff.begin(), eff.end());
    r.eff_end = static_cast<int>(eff_.size());
    ops_.push_back(r);
  };
  for (size_t o = 0; o < task.operators.size(); ++o) {
    const GroundOperator& g = task.operators[o];
    int64_t cost = g.action < 0 ? 0 : (unit_cost ? 1 : g.cost);
    std::vector<int> base = g.pre_pos;
    for (int x : g.pre_neg) base.push_back(neg_prop_[x]);
    pre = base;
    eff = g.add;
    for (int x : g.del) {
      if (neg_prop_[x] >= 0) eff.push_back(neg_prop_[x]);
    }
    add_op(static_cast<int>(o), cost);
    for (const GroundConditionalEffect& e : g.conditional) {
      pre = base;
      pre.insert(pre.end(), e.pre_pos.begin(), e.pre_pos.end());
      for (int x : e.pre_neg) pre.push_back(neg_prop_[x]);
      eff.clear();
      if (!e.is_delete) {
        eff.push_back(e.fact);
      } else if (neg_prop_[e.fact] >= 0) {
        eff.push_back(neg_prop_[e.fact]);
      }
      add_op(static_cast<int>(o), cost);
    }
  }
  // Proposition -> operators that need it, as compressed rows.
  pre_of_begin_.assign(num_props_ + 1, 0);
  for (const RelaxedOp& r : ops_) {
    for (int i = r.pre_begin; i < r.pre_end; ++i) ++pre_of_begin_[pre_[i] + 1];
  }
  for (int p = 0; p < num_props_; ++p) pre_of_begin_[p + 1] += pre_of_begin_[p];
  pre_of_.resize(pre_.size());
  std::vector<int> fill(pre_of_begin_.begin(), pre_of_begin_.end() - 1);
  for (size_t r = 0; r < ops_.size(); ++r) {
    for (int i = ops_[r].pre_begin; i < ops_[r].pre_end; ++i)
      pre_of_[fill[pre_[i]]++] = static_cast<int>(r);
    if (ops_[r].pre_begin == ops_[r].pre_end) no_pre_ops_.push_back(static_cast<int>(r));
  }
  goal_ = task.goal_pos;
  for (int x : task.goal_neg) goal_.push_back(neg_prop_[x]);
  std::sort(goal_.begin(), goal_.end());
  goal_.erase(std::unique(goal_.begin(), goal_.end()), goal_.end());
  cost_.resize(num_props_);
  supporter_.resize(num_props_);
  unsatisfied_.resize(ops_.size());
  for (const RelaxedOp& r : ops_) {
    num_pre_.push_back(r.pre_end - r.pre_begin);
    if (r.cost > 1) small_costs_ = false;
  }
  op_cost_.resize(ops_.size());
  mark_.assign(num_props_, 0);
  op_mark_.assign(ops_.size(), 0);
  ground_mark_.assign(task.operators.size(), 0);
}

int64_t RelaxedTask::Explore(StateBits state, Combine combine) {
  return small_costs_ ? ExploreWith(buckets_, state, combine) : ExploreWith(heap_, state, combine);
}

template <typename Queue>
int64_t RelaxedTask::ExploreWith(Queue& queue, StateBits state, Combine combine) {
  constexpr int64_t kInf = Heuristic::kDeadEnd;
  std::fill(cost_.begin(), cost_.end(), kInf);
  std::copy(num_pre_.begin(), num_pre_.end(), unsatisfied_.begin());
  std::fill(op_cost_.begin(), op_cost_.end(), 0);
  queue.clear();
  Seed(queue, state);
  ++generation_;
  int goals_left = 0;
  for (int g : goal_) {
    if (mark_[g] != generation_) {
      mark_[g] = generation_;
      ++goals_left;
    }
  }
  auto fire = [&](int r) {
    int64_t v = op_cost_[r] + ops_[r].cost;
    for (int i = ops_[r].eff_begin; i < ops_[r].eff_end; ++i) {
      int e = eff_[i];
      if (v < cost_[e]) {
        cost_[e] = v;
        supporter_[e] = r;
        queue.push(static_cast<uint64_t>(v), e);
      }
    }
  };
  for (int r : no_pre_ops_) fire(r);
  while (!queue.empty() && goals_left > 0) {
    auto [c, p] = queue.pop();
    if (static_cast<int64_t>(c) > cost_[p]) continue;
    if (mark_[p] == generation_) {
      mark_[p] = 0;
      --goals_left;
    }
    for (int i = pre_of_begin_[p]; i < pre_of_begin_[p + 1]; ++i) {
      int r = pre_of_[i];
      int64_t ci = static_cast<int64_t>(c);
      op_cost_[r] = combine == Combine::kSum ? op_cost_[r] + ci : std::max(op_cost_[r], ci);
      if (--unsatisfied_[r] == 0) fire(r);
    }
  }
  int64_t h = 0;
  for (int g : goal_) {
    if (cost_[g] == kInf) return kInf;
    h = combine == Combine::kSum ? h + cost_[g] : std::max(h, cost_[g]);
  }
  return h;
}

template <typename Queue>
void RelaxedTask::Seed(Queue& queue, StateBits state) {
  const int f = task_.num_facts();
  for (int w = 0; w * 64 < f; ++w) {
    uint64_t bits = state[w];
    while (bits) {
      int p = w * 64 + __builtin_ctzll(bits);
      bits &= bits - 1;
      cost_[p] = 0;
      supporter_[p] = -1;
      queue.push(0, p);
    }
  }
  for (int x : negated_facts_) {
    if (!Holds(state, x)) {
      cost_[neg_prop_[x]] = 0;
      supporter_[neg_prop_[x]] = -1;
      queue.push(0, neg_prop_[x]);
    }
  }
}

void RelaxedTask::TrueProps(StateBits state, std::vector<int>* out) const {
  out->clear();
  const int f = task_.num_facts();
  for (int w = 0; w * 64 < f; ++w) {
    for (uint64_t bits = state[w]; bits; bits &= bits - 1)
      out->push_back(w * 64 + __builtin_ctzll(bits));
  }
  for (int x : negated_facts_) {
    if (!Holds(state, x)) out->push_back(neg_prop_[x]);
  }
}

int64_t RelaxedTask::RelaxedPlan(std::vector<int>* preferred) {
  ++generation_;
  if (preferred) preferred->clear();
  int64_t h = 0;
  stack_.assign(goal_.begin(), goal_.end());
  while (!stack_.empty()) {
    int p = stack_.back();
    stack_.pop_back();
    if (mark_[p] == generation_) continue;
    mark_[p] = generation_;
    int r = supporter_[p];
    if (r < 0) continue;  // true in the state
    if (op_mark_[r] == generation_) continue;
    op_mark_[r] = generation_;
    int g = ops_[r].op;
    if (ground_mark_[g] != generation_) {
      ground_mark_[g] = generation_;
      h += ops_[r].cost;
      // Its preconditions cost 0: they hold in the state (only zero-cost
      // operators could make a cost-0 proposition that does not; preferred
      // operators are hints, the search only applies applicable ones).
      if (preferred && op_cost_[r] == 0) preferred->push_back(g);
    }
    for (int i = ops_[r].pre_begin; i < ops_[r].pre_end; ++i) {
      if (mark_[pre_[i]] != generation_) stack_.push_back(pre_[i]);
    }
  }
  return h;
}

namespace {

class RelaxationHeuristicImpl final : public Heuristic {
 public:
  // Greedy search only needs guidance, so FF and h_add count actions (unit
  // cost), which is cheaper and usually guides better; h_max keeps the real
  // costs to stay admissible.
  RelaxationHeuristicImpl(const Task& task, RelaxationHeuristic kind)
      : kind_(kind),
        relaxed_(task, /*unit_cost=*/kind != RelaxationHeuristic::kMax &&
                           kind != RelaxationHeuristic::kFfCost) {}

  int64_t Evaluate(StateBits state, std::vector<int>* preferred) override {
    if (preferred) preferred->clear();
    if (kind_ == RelaxationHeuristic::kMax) {
      return relaxed_.Explore(state, RelaxedTask::Combine::kMax);
    }
    int64_t h = relaxed_.Explore(state, RelaxedTask::Combine::kSum);
    if (h == kDeadEnd) return h;
    if (kind_ == RelaxationHeuristic::kFf || kind_ == RelaxationHeuristic::kFfCost) {
      return relaxed_.RelaxedPlan(preferred);
    }
    if (preferred) relaxed_.RelaxedPlan(preferred);
    return h;
  }
  bool admissible() const override { return kind_ == RelaxationHeuristic::kMax; }

 private:
  RelaxationHeuristic kind_;
  RelaxedTask relaxed_;
};

}  // namespace

std::unique_ptr<Heuristic> MakeRelaxationHeuristic(const Task& task, RelaxationHeuristic kind) {
  return std::make_unique<RelaxationHeuristicImpl>(task, kind);
}

}  // namespace roar::planner
