// Heuristics over ground tasks: an interface, and a registry by name in
// which each heuristic registers itself from its own .cc.
#pragma once

#include <climits>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/planner/task.h"

namespace roar::planner {

// A state as the search hands it out: one bit per fact of the task, in
// 64-bit words (fact f is bit f % 64 of word f / 64).
using StateBits = const uint64_t*;

// Whether fact `f` holds in `s`.
inline bool Holds(StateBits s, int f) { return (s[f >> 6] >> (f & 63)) & 1; }

// Estimates the cost from a state to the goal.
class Heuristic {
 public:
  // The value of a state from which the goal is provably unreachable.
  static constexpr int64_t kDeadEnd = INT64_MAX;

  virtual ~Heuristic() = default;
  // The estimate for `state`, or kDeadEnd. When `preferred` is given, it
  // receives operators the heuristic recommends (helpful actions); every one
  // of them is applicable in `state`.
  virtual int64_t Evaluate(StateBits state, std::vector<int>* preferred) = 0;
  // Whether the estimate never exceeds the optimal cost (for A*).
  virtual bool admissible() const = 0;
};

// Creates a heuristic for a task (which outlives it).
using HeuristicFactory = std::unique_ptr<Heuristic> (*)(const Task& task);

// Registers a heuristic at static-initialisation time, in its own .cc:
//   const HeuristicRegistrar kFf("ff", "FF relaxed plans", &MakeFf);
class HeuristicRegistrar {
 public:
  HeuristicRegistrar(std::string name, std::string summary, HeuristicFactory factory);
};

// Creates the heuristic called `name`; NOT_FOUND names the known ones.
absl::StatusOr<std::unique_ptr<Heuristic>> MakeHeuristic(const std::string& name, const Task& task);

// (name, summary) of every registered heuristic, ordered by name.
std::vector<std::pair<std::string, std::string>> RegisteredHeuristics();

}  // namespace roar::planner
