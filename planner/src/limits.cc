// The termination condition shared by grounding and search.
#include "roar/planner/limits.h"

#include <cmath>

namespace roar::planner {

std::string_view SearchStatusName(SearchStatus status) {
  switch (status) {
    case SearchStatus::kSolved:
      return "solved";
    case SearchStatus::kUnsolvable:
      return "unsolvable";
    case SearchStatus::kTimeLimit:
      return "time-limit";
    case SearchStatus::kExpansionLimit:
      return "expansion-limit";
    case SearchStatus::kMemoryLimit:
      return "memory-limit";
    case SearchStatus::kStopped:
      return "stopped";
  }
  return "unknown";
}

TerminationCondition::TerminationCondition(Limits limits, std::stop_token stop)
    : limits_(limits), stop_(std::move(stop)), start_(std::chrono::steady_clock::now()) {
  if (std::isfinite(limits_.time_seconds)) {
    has_deadline_ = true;
    deadline_ = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(std::max(0.0, limits_.time_seconds)));
  }
}

std::optional<SearchStatus> TerminationCondition::Check(int64_t expansions,
                                                        int64_t memory_bytes) const {
  if (stop_.stop_requested()) return SearchStatus::kStopped;
  if (limits_.max_expansions >= 0 && expansions >= limits_.max_expansions) {
    return SearchStatus::kExpansionLimit;
  }
  if (limits_.max_memory_bytes >= 0 && memory_bytes > limits_.max_memory_bytes) {
    return SearchStatus::kMemoryLimit;
  }
  if (has_deadline_ && std::chrono::steady_clock::now() >= deadline_) {
    return SearchStatus::kTimeLimit;
  }
  return std::nullopt;
}

double TerminationCondition::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

}  // namespace roar::planner
