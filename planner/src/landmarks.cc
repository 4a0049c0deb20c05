// h^1 fact landmarks by label propagation and the landmark-count heuristic.
#include "landmarks.h"

#include <algorithm>
#include <iterator>

namespace roar::planner {

Landmarks::Landmarks(const RelaxedTask& relaxed, int64_t work_budget) {
  const int n = relaxed.num_props();
  const auto& ops = relaxed.ops();
  const auto& pre = relaxed.pre();
  const auto& eff = relaxed.eff();
  // Proposition -> relaxed operators that need it; cheapest achievers.
  std::vector<int> begin(n + 1, 0), items;
  for (const auto& r : ops) {
    for (int i = r.pre_begin; i < r.pre_end; ++i) ++begin[pre[i] + 1];
  }
  for (int p = 0; p < n; ++p) begin[p + 1] += begin[p];
  items.resize(begin[n]);
  std::vector<int> fill(begin.begin(), begin.end() - 1);
  std::vector<int64_t> min_cost(n, Heuristic::kDeadEnd);
  const Task& task = relaxed.task();
  for (size_t r = 0; r < ops.size(); ++r) {
    for (int i = ops[r].pre_begin; i < ops[r].pre_end; ++i) items[fill[pre[i]]++] = int(r);
    int64_t c = task.IsArtificial(ops[r].op) ? 0 : task.operators[ops[r].op].cost;
    for (int i = ops[r].eff_begin; i < ops[r].eff_end; ++i) {
      min_cost[eff[i]] = std::min(min_cost[eff[i]], c);
    }
  }
  const auto& goal = relaxed.goal();
  for (int g : goal) goal_min_cost_.push_back(min_cost[g] == Heuristic::kDeadEnd ? 0 : min_cost[g]);

  // LM sets as sorted vectors (they are small in practice); `defined` marks
  // propositions reached so far.
  std::vector<std::vector<int>> lm(n);
  std::vector<char> defined(n, 0), queued(n, 0);
  std::vector<int> missing(ops.size());
  for (size_t r = 0; r < ops.size(); ++r) missing[r] = ops[r].pre_end - ops[r].pre_begin;
  std::vector<int> init;
  std::vector<uint64_t> words(std::max<size_t>((task.num_facts() + 63) / 64, 1), 0);
  for (int f : task.init) words[f >> 6] |= uint64_t{1} << (f & 63);
  relaxed.TrueProps(words.data(), &init);
  std::vector<char> initially(n, 0);
  std::vector<int> queue;
  size_t head = 0;
  for (int p : init) {
    initially[p] = 1;
    defined[p] = 1;
    lm[p] = {p};
    for (int k = begin[p]; k < begin[p + 1]; ++k) --missing[items[k]];
  }
  int64_t work = 0;
  std::vector<int> label, next;
  // Applies relaxed operator r (every precondition defined).
  auto apply = [&](int r) {
    label.clear();
    for (int i = ops[r].pre_begin; i < ops[r].pre_end; ++i) {
      const auto& l = lm[pre[i]];
      next.clear();
      std::set_union(label.begin(), label.end(), l.begin(), l.end(), std::back_inserter(next));
      label.swap(next);
      work += static_cast<int64_t>(label.size());
    }
    for (int i = ops[r].eff_begin; i < ops[r].eff_end; ++i) {
      int e = eff[i];
      if (initially[e]) continue;
      next.clear();
      if (!defined[e]) {
        next = label;
        next.insert(std::lower_bound(next.begin(), next.end(), e), e);
        defined[e] = 1;
        for (int k = begin[e]; k < begin[e + 1]; ++k) --missing[items[k]];
      } else {
        // LM(e) ∩ (label ∪ {e}).
        for (int x : lm[e]) {
          if (x == e || std::binary_search(label.begin(), label.end(), x)) next.push_back(x);
        }
        if (next.size() == lm[e].size()) continue;
      }
      work += static_cast<int64_t>(next.size());
      lm[e].swap(next);
      if (!queued[e]) {
        queued[e] = 1;
        queue.push_back(e);
      }
    }
  };
  // Operators without preconditions fire first; then, for each changed
  // proposition, the operators that need it and are reachable.
  for (size_t r = 0; r < ops.size(); ++r) {
    if (missing[r] == 0) apply(static_cast<int>(r));
  }
  for (int p : init) {
    queue.push_back(p);
    queued[p] = 1;
  }
  while (head < queue.size()) {
    if (work > work_budget) {
      complete_ = false;
      break;
    }
    int p = queue[head++];
    queued[p] = 0;
    for (int k = begin[p]; k < begin[p + 1]; ++k) {
      int r = items[k];
      if (missing[r] == 0) apply(r);
    }
    if (head > (1u << 20) && head * 2 > queue.size()) {
      queue.erase(queue.begin(), queue.begin() + static_cast<std::ptrdiff_t>(head));
      head = 0;
    }
  }
  if (!complete_) return;
  // Landmark -> the goals it serves (goals unreachable in the relaxation
  // have no landmarks; the other heuristics report the dead end).
  std::vector<int> index(n, -1);
  std::vector<char> is_goal(n, 0);
  for (int g : goal) is_goal[g] = 1;
  for (size_t gi = 0; gi < goal.size(); ++gi) {
    int g = goal[gi];
    if (!defined[g]) continue;
    for (int x : lm[g]) {
      if (initially[x] || is_goal[x]) continue;
      if (index[x] < 0) {
        index[x] = static_cast<int>(landmarks_.size());
        landmarks_.push_back({x, {}, min_cost[x] == Heuristic::kDeadEnd ? 0 : min_cost[x]});
      }
      landmarks_[index[x]].goals.push_back(static_cast<int>(gi));
    }
  }
}

namespace {

class LandmarkCountHeuristic final : public Heuristic {
 public:
  LandmarkCountHeuristic(const Task& task, bool unit_cost)
      : relaxed_(task, unit_cost), landmarks_(relaxed_), unit_cost_(unit_cost) {
    const int n = relaxed_.num_props();
    // Proposition -> relaxed operators adding it, for preferred operators.
    adders_begin_.assign(n + 1, 0);
    const auto& ops = relaxed_.ops();
    const auto& eff = relaxed_.eff();
    for (const auto& r : ops) {
      for (int i = r.eff_begin; i < r.eff_end; ++i) ++adders_begin_[eff[i] + 1];
    }
    for (int p = 0; p < n; ++p) adders_begin_[p + 1] += adders_begin_[p];
    adders_.resize(adders_begin_[n]);
    std::vector<int> fill(adders_begin_.begin(), adders_begin_.end() - 1);
    for (size_t r = 0; r < ops.size(); ++r) {
      for (int i = ops[r].eff_begin; i < ops[r].eff_end; ++i) adders_[fill[eff[i]]++] = int(r);
    }
    true_.assign(n, 0);
  }

  int64_t Evaluate(StateBits state, std::vector<int>* preferred) override {
    if (preferred) preferred->clear();
    relaxed_.TrueProps(state, &props_);
    ++stamp_;
    for (int p : props_) true_[p] = stamp_;
    const auto& goal = relaxed_.goal();
    goal_false_.resize(goal.size());
    needed_.clear();
    int64_t h = 0;
    for (size_t g = 0; g < goal.size(); ++g) {
      goal_false_[g] = true_[goal[g]] != stamp_;
      if (!goal_false_[g]) continue;
      h += unit_cost_ ? 1 : landmarks_.goal_min_cost()[g];
      needed_.push_back(goal[g]);
    }
    for (const Landmarks::Landmark& l : landmarks_.landmarks()) {
      if (true_[l.prop] == stamp_) continue;
      bool needed =
          std::any_of(l.goals.begin(), l.goals.end(), [&](int g) { return goal_false_[g]; });
      if (!needed) continue;
      h += unit_cost_ ? 1 : l.min_cost;
      needed_.push_back(l.prop);
    }
    if (preferred) Preferred(preferred);
    return h;
  }
  bool admissible() const override { return false; }

 private:
  // The applicable operators that add a needed proposition.
  void Preferred(std::vector<int>* out) {
    const auto& ops = relaxed_.ops();
    const auto& pre = relaxed_.pre();
    ++op_stamp_;
    if (op_mark_.size() < relaxed_.task().operators.size()) {
      op_mark_.assign(relaxed_.task().operators.size(), 0);
    }
    for (int p : needed_) {
      for (int k = adders_begin_[p]; k < adders_begin_[p + 1]; ++k) {
        const auto& r = ops[adders_[k]];
        if (op_mark_[r.op] == op_stamp_) continue;
        bool applicable = true;
        for (int i = r.pre_begin; i < r.pre_end && applicable; ++i) {
          applicable = true_[pre[i]] == stamp_;
        }
        if (!applicable) continue;
        op_mark_[r.op] = op_stamp_;
        out->push_back(r.op);
      }
    }
  }

  RelaxedTask relaxed_;
  Landmarks landmarks_;
  bool unit_cost_;
  std::vector<int> adders_begin_, adders_;
  // Per evaluation.
  std::vector<int> props_;
  std::vector<uint32_t> true_;
  uint32_t stamp_ = 0;
  std::vector<char> goal_false_;
  std::vector<int> needed_;
  std::vector<uint32_t> op_mark_;
  uint32_t op_stamp_ = 0;
};

std::unique_ptr<Heuristic> MakeUnitLandmarkCount(const Task& task) {
  return MakeLandmarkCount(task, /*unit_cost=*/true);
}

const HeuristicRegistrar kRegistered(
    "lmcount", "landmark count: goals and h^1 fact landmarks still needed (inadmissible)",
    &MakeUnitLandmarkCount);

}  // namespace

std::unique_ptr<Heuristic> MakeLandmarkCount(const Task& task, bool unit_cost) {
  return std::make_unique<LandmarkCountHeuristic>(task, unit_cost);
}

}  // namespace roar::planner
