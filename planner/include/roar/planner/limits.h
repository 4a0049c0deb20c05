// Resource limits of planning and the termination condition that grounding
// and search check in their loops.
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <optional>
#include <stop_token>
#include <string_view>

namespace roar::planner {

// Why a search ended.
enum class SearchStatus {
  kSolved,          // a plan was found
  kUnsolvable,      // the search space was exhausted: there is no plan
  kTimeLimit,       // the time limit passed
  kExpansionLimit,  // the expansion budget was used up
  kMemoryLimit,     // the search data outgrew the memory limit
  kStopped,         // the caller's stop token asked to stop
};

// "solved", "unsolvable", "time-limit", "expansion-limit", "memory-limit", "stopped".
std::string_view SearchStatusName(SearchStatus status);

// Limits of one planning run; the defaults are unlimited.
struct Limits {
  // Wall time from the creation of the termination condition.
  double time_seconds = std::numeric_limits<double>::infinity();
  // Expanded states; negative means unlimited.
  int64_t max_expansions = -1;
  // Bytes of search data (state registry and open lists); negative means unlimited.
  int64_t max_memory_bytes = -1;
};

// The termination condition: a deadline, budgets and an optional stop token.
// Loops call Check() every few iterations; it reads the clock.
class TerminationCondition {
 public:
  explicit TerminationCondition(Limits limits = {}, std::stop_token stop = {});

  // The reason to stop now (never kSolved/kUnsolvable), or nullopt to go on.
  std::optional<SearchStatus> Check(int64_t expansions = 0, int64_t memory_bytes = 0) const;
  // Seconds since construction.
  double ElapsedSeconds() const;
  const Limits& limits() const { return limits_; }

 private:
  Limits limits_;
  std::stop_token stop_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point deadline_;
  bool has_deadline_ = false;
};

}  // namespace roar::planner
