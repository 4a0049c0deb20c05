// Successor generation, goal tests and plan extraction.
#include "search_common.h"

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"

namespace roar::planner {
namespace {

// A precondition as a sortable key: fact * 2 + (negated ? 1 : 0).
std::vector<int> Conditions(const GroundOperator& op) {
  std::vector<int> c;
  for (int f : op.pre_pos) c.push_back(f * 2);
  for (int f : op.pre_neg) c.push_back(f * 2 + 1);
  std::sort(c.begin(), c.end());
  return c;
}

}  // namespace

SuccessorGenerator::SuccessorGenerator(const Task& task) {
  std::vector<std::vector<int>> conds(task.operators.size());
  for (size_t o = 0; o < task.operators.size(); ++o) conds[o] = Conditions(task.operators[o]);
  // Work items: a node to fill, the operators routed to it, how many of
  // their conditions are already tested.
  std::vector<size_t> cursor(task.operators.size(), 0);
  struct Work {
    int node;
    std::vector<int> ops;
  };
  std::vector<Work> work;
  std::vector<int> all(task.operators.size());
  for (size_t o = 0; o < all.size(); ++o) all[o] = static_cast<int>(o);
  nodes_.push_back({});
  work.push_back({0, std::move(all)});
  while (!work.empty()) {
    Work w = std::move(work.back());
    work.pop_back();
    std::vector<int> done, rest;
    int min_fact = INT32_MAX;
    for (int o : w.ops) {
      if (cursor[o] == conds[o].size()) {
        done.push_back(o);
      } else {
        rest.push_back(o);
        min_fact = std::min(min_fact, conds[o][cursor[o]] / 2);
      }
    }
    Node& n = nodes_[w.node];
    n.ops_begin = static_cast<int>(ops_.size());
    ops_.insert(ops_.end(), done.begin(), done.end());
    n.ops_end = static_cast<int>(ops_.size());
    if (rest.empty()) continue;
    std::vector<int> yes, no, any;
    for (int o : rest) {
      int c = conds[o][cursor[o]];
      if (c / 2 != min_fact) {
        any.push_back(o);
      } else {
        ++cursor[o];
        (c % 2 == 0 ? yes : no).push_back(o);
      }
    }
    nodes_[w.node].fact = min_fact;
    auto child = [&](std::vector<int>& ops) {
      if (ops.empty()) return -1;
      int id = static_cast<int>(nodes_.size());
      nodes_.push_back({});
      work.push_back({id, std::move(ops)});
      return id;
    };
    int t = child(yes);
    int f = child(no);
    int a = child(any);
    nodes_[w.node].child_true = t;
    nodes_[w.node].child_false = f;
    nodes_[w.node].child_any = a;
  }
}

void SuccessorGenerator::Applicable(StateBits state, std::vector<int>* out) const {
  out->clear();
  if (nodes_.empty()) return;
  stack_.clear();
  stack_.push_back(0);
  while (!stack_.empty()) {
    const Node& n = nodes_[stack_.back()];
    stack_.pop_back();
    out->insert(out->end(), ops_.begin() + n.ops_begin, ops_.begin() + n.ops_end);
    if (n.fact < 0) continue;
    if (n.child_any >= 0) stack_.push_back(n.child_any);
    int c = Holds(state, n.fact) ? n.child_true : n.child_false;
    if (c >= 0) stack_.push_back(c);
  }
}

void ApplyOperator(const Task& task, int op, StateBits state, size_t num_words, uint64_t* out) {
  const GroundOperator& o = task.operators[op];
  std::copy(state, state + num_words, out);
  if (o.conditional.empty()) {
    for (int f : o.del) out[f >> 6] &= ~(uint64_t{1} << (f & 63));
    for (int f : o.add) out[f >> 6] |= uint64_t{1} << (f & 63);
    return;
  }
  // Conditions are read in the old state; deletes go first, then adds.
  thread_local std::vector<int> adds;
  adds.assign(o.add.begin(), o.add.end());
  for (int f : o.del) out[f >> 6] &= ~(uint64_t{1} << (f & 63));
  for (const GroundConditionalEffect& e : o.conditional) {
    if (!ConditionsHold(state, e.pre_pos, e.pre_neg)) continue;
    if (e.is_delete) {
      out[e.fact >> 6] &= ~(uint64_t{1} << (e.fact & 63));
    } else {
      adds.push_back(e.fact);
    }
  }
  for (int f : adds) out[f >> 6] |= uint64_t{1} << (f & 63);
}

bool IsGoal(const Task& task, StateBits state) {
  return ConditionsHold(state, task.goal_pos, task.goal_neg);
}

std::vector<uint64_t> InitialState(const Task& task, size_t num_words) {
  std::vector<uint64_t> s(std::max<size_t>(num_words, 1), 0);
  for (int f : task.init) s[f >> 6] |= uint64_t{1} << (f & 63);
  return s;
}

namespace {

// The cheapest operator applicable in `from` whose successor, passed
// through `map` (which may rewrite it in place), equals `to`; -1 if none.
template <typename Map>
int CheapestStep(const Task& task, const SuccessorGenerator& successors, StateBits from,
                 const std::vector<uint64_t>& to, Map map, std::vector<int>* applicable,
                 std::vector<uint64_t>* next) {
  successors.Applicable(from, applicable);
  int best = -1;
  for (int op : *applicable) {
    ApplyOperator(task, op, from, next->size(), next->data());
    map(next->data());
    if (*next != to) continue;
    if (best < 0 || task.operators[op].cost < task.operators[best].cost) best = op;
  }
  return best;
}

void Unchanged(uint64_t*) {}

// ExtractPlan over representatives: r = tau(c) relates the real state r to
// the stored representative c (fact x of c is fact tau[x] of r); each step
// finds the stored step c -> c' (c' the representative of apply(c, op)),
// then the real operator that turns r into tau(apply(c, op)), and carries
// tau over to c'.
absl::StatusOr<std::vector<int>> ExtractSymmetricPlan(
    const Task& task, const StateRegistry& registry, const SuccessorGenerator& successors,
    const std::vector<uint32_t>& chain, const StateSymmetries& symmetries, int64_t* cost) {
  const size_t words = std::max<size_t>(registry.num_words(), 1);
  const auto facts = static_cast<size_t>(task.num_facts());
  std::vector<int> tau(facts), moved(facts), next_tau(facts);
  std::vector<int> applicable, plan;
  std::vector<uint64_t> real = InitialState(task, words), c(words), c2(words), next(words),
                        rep(words), target(words);
  auto canonical = [&](uint64_t* s) { symmetries.Canonicalize(s); };
  // Fact f of a state s is fact moved[f] of its representative and fact
  // tau[f] of the real state: tau moves on to the representative.
  auto carry_tau = [&] {
    for (size_t f = 0; f < facts; ++f) next_tau[moved[f]] = tau[f];
    tau.swap(next_tau);
  };
  auto broken = [](const std::string& what) {
    return absl::InternalError(absl::StrCat("mapping the plan back from symmetric states: ", what,
                                            " (plan again with --no-symmetry, and report the "
                                            "task)"));
  };
  for (size_t f = 0; f < facts; ++f) tau[f] = static_cast<int>(f);
  rep = real;
  symmetries.Canonicalize(rep.data(), &moved);
  carry_tau();
  int64_t total = 0;
  for (size_t i = 0; i + 1 < chain.size(); ++i) {
    registry.Unpack(chain[i], c.data());
    registry.Unpack(chain[i + 1], c2.data());
    int best = CheapestStep(task, successors, c.data(), c2, canonical, &applicable, &next);
    if (best < 0) {
      return broken(absl::StrCat("no operator leads to the stored successor at step ", i + 1));
    }
    ApplyOperator(task, best, c.data(), words, next.data());
    std::fill(target.begin(), target.end(), 0);
    for (size_t f = 0; f < facts; ++f) {
      if (Holds(next.data(), static_cast<int>(f))) {
        target[tau[f] >> 6] |= uint64_t{1} << (tau[f] & 63);
      }
    }
    rep = next;
    symmetries.Canonicalize(rep.data(), &moved);
    int real_op =
        CheapestStep(task, successors, real.data(), target, Unchanged, &applicable, &next);
    if (real_op < 0) {
      return broken(absl::StrCat("no operator of the real state matches step ", i + 1));
    }
    real = target;
    carry_tau();
    total += task.operators[real_op].cost;
    plan.push_back(real_op);
  }
  if (!IsGoal(task, real.data())) return broken("the mapped plan misses the goal");
  *cost = total;
  return plan;
}

}  // namespace

StateSymmetries FindSymmetries(const Task& task, bool enabled, SearchStatistics* stats) {
  if (!enabled) return {};
  StateSymmetries s = StateSymmetries::Find(task);
  stats->symmetry_generators = s.num_generators();
  stats->symmetric_objects = s.symmetric_objects();
  return s;
}

absl::StatusOr<std::vector<int>> ExtractPlan(const Task& task, const StateRegistry& registry,
                                             const SuccessorGenerator& successors, uint32_t goal,
                                             int64_t* cost, const StateSymmetries* symmetries) {
  std::vector<uint32_t> chain;
  for (uint32_t s = goal; s != StateRegistry::kNone; s = registry.parent(s)) chain.push_back(s);
  std::reverse(chain.begin(), chain.end());
  if (symmetries != nullptr && !symmetries->empty()) {
    return ExtractSymmetricPlan(task, registry, successors, chain, *symmetries, cost);
  }
  size_t words = std::max<size_t>(registry.num_words(), 1);
  std::vector<uint64_t> parent(words), child(words), next(words);
  std::vector<int> applicable, plan;
  *cost = 0;
  for (size_t i = 0; i + 1 < chain.size(); ++i) {
    registry.Unpack(chain[i], parent.data());
    registry.Unpack(chain[i + 1], child.data());
    int best = CheapestStep(task, successors, parent.data(), child, Unchanged, &applicable, &next);
    if (best < 0) continue;  // cannot happen: the child was generated from the parent
    if (task.IsArtificial(best)) continue;
    *cost += task.operators[best].cost;
    plan.push_back(best);
  }
  return plan;
}

void RecordRegistry(const StateRegistry& registry, SearchStatistics* stats) {
  stats->stored_states = static_cast<int64_t>(registry.size());
  stats->registry_bytes = static_cast<int64_t>(registry.allocated_bytes());
  stats->packed_state_bytes = static_cast<int64_t>(registry.packed_bytes());
  if (registry.size() == 0) return;
  double n = static_cast<double>(registry.size());
  stats->bytes_per_state = static_cast<double>(registry.used_bytes()) / n;
  stats->allocated_bytes_per_state = static_cast<double>(registry.allocated_bytes()) / n;
}

}  // namespace roar::planner
