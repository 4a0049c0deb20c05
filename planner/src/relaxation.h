// The delete relaxation of a ground task and the cost propagation (h_add,
// h_max) over it that the FF, h_add and h_max heuristics share.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "roar/planner/heuristic.h"

namespace roar::planner {

// A monotone priority queue (radix heap) for Dijkstra-like propagation:
// popped keys never decrease.
class RadixHeap {
 public:
  bool empty() const { return size_ == 0; }
  void clear();
  // `key` must be at least the last popped key.
  void push(uint64_t key, int value);
  // Removes and returns the entry with the smallest key.
  std::pair<uint64_t, int> pop();

 private:
  static int Bucket(uint64_t key, uint64_t last);
  std::vector<std::pair<uint64_t, int>> buckets_[65];
  uint64_t last_ = 0;
  size_t size_ = 0;
};

// A monotone queue of small integer keys: one bucket per key, last in
// first out within it. Pushes and pops are inline: the explorations call
// them once per proposition.
class BucketQueue {
 public:
  bool empty() const { return size_ == 0; }
  void clear();
  void push(uint64_t key, int value) {
    if (key >= buckets_.size()) buckets_.resize(key + 1);
    // The first key of a run need not be 0 (incremental explorations).
    if (size_ == 0 || key < current_) current_ = key;
    buckets_[key].push_back(value);
    ++size_;
  }
  std::pair<uint64_t, int> pop() {
    while (buckets_[current_].empty()) ++current_;
    int v = buckets_[current_].back();
    buckets_[current_].pop_back();
    --size_;
    return {current_, v};
  }

 private:
  std::vector<std::vector<int>> buckets_;
  size_t current_ = 0;
  size_t size_ = 0;
};

// Propositions are the task's facts plus one "fact is false" proposition
// for each fact some precondition, effect condition or goal requires false,
// so that negative conditions keep their weight in the relaxation. Relaxed
// operators: one per ground operator (its unconditional effects) and one per
// conditional effect (its condition joins the precondition).
class RelaxedTask {
 public:
  // With `unit_cost`, every operator costs 1 (cheaper guidance for greedy
  // search); otherwise its real cost.
  RelaxedTask(const Task& task, bool unit_cost);

  enum class Combine { kSum, kMax };
  // Propagates costs from `state`. Returns the goal cost (sum or max over the
  // goal propositions), or Heuristic::kDeadEnd.
  int64_t Explore(StateBits state, Combine combine);

  // After Explore(kSum): marks a relaxed plan by following best supporters
  // back from the goal. Returns its cost; the ground operators of the plan
  // whose preconditions hold in the explored state go to `preferred`.
  int64_t RelaxedPlan(std::vector<int>* preferred);

  const Task& task() const { return task_; }

  // A relaxed operator: preconditions pre()[pre_begin, pre_end), effects
  // eff()[eff_begin, eff_end), both proposition ids.
  struct RelaxedOp {
    int op;  // ground operator
    int64_t cost;
    int pre_begin, pre_end;
    int eff_begin, eff_end;
  };
  int num_props() const { return num_props_; }
  const std::vector<RelaxedOp>& ops() const { return ops_; }
  const std::vector<int>& pre() const { return pre_; }
  const std::vector<int>& eff() const { return eff_; }
  const std::vector<int>& goal() const { return goal_; }
  // The propositions true in `state` (facts, and "false" propositions of
  // facts that do not hold), appended to `out` (cleared first).
  void TrueProps(StateBits state, std::vector<int>* out) const;

 private:
  template <typename Queue>
  int64_t ExploreWith(Queue& queue, StateBits state, Combine combine);
  template <typename Queue>
  void Seed(Queue& queue, StateBits state);

  const Task& task_;
  int num_props_ = 0;
  std::vector<int> neg_prop_;  // fact -> its "false" proposition or -1
  std::vector<int> negated_facts_;
  std::vector<RelaxedOp> ops_;
  std::vector<int> pre_, eff_;
  std::vector<int> pre_of_begin_, pre_of_;  // proposition -> relaxed ops (CSR)
  std::vector<int> no_pre_ops_;
  std::vector<int> goal_;
  // Per evaluation.
  std::vector<int64_t> cost_;
  std::vector<int> supporter_;
  std::vector<int> unsatisfied_;
  std::vector<int> num_pre_;  // per relaxed op, copied into unsatisfied_
  bool small_costs_ = true;   // every relaxed op costs 0 or 1: bucket queue
  std::vector<int64_t> op_cost_;
  RadixHeap heap_;
  BucketQueue buckets_;
  std::vector<uint32_t> mark_;  // generation stamps: proposition / op marked
  std::vector<uint32_t> op_mark_;
  std::vector<uint32_t> ground_mark_;
  uint32_t generation_ = 0;
  std::vector<int> stack_;
};

// The heuristics read off the relaxation.
enum class RelaxationHeuristic {
  kFf,      // relaxed plan length (unit costs), helpful actions
  kAdd,     // h_add (unit costs), helpful actions from the relaxed plan
  kMax,     // h_max with the real costs (admissible), no helpful actions
  kFfCost,  // relaxed plan cost with the real costs, helpful actions
};

// Creates one of them for `task` (which outlives it).
std::unique_ptr<Heuristic> MakeRelaxationHeuristic(const Task& task, RelaxationHeuristic kind);

}  // namespace roar::planner
