// Plans as sequences of named actions, and the IPC plan file format
// (`(action arg ...)` per line) that VAL and other validators read.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/planner/task.h"

namespace roar::planner {

// One plan step: an action schema name and its arguments (object names),
// lower case like every name the parser stores.
struct PlanStep {
  std::string action;
  std::vector<std::string> args;

  // `(action arg ...)`.
  std::string ToString() const;
  bool operator==(const PlanStep&) const = default;
};

// The steps of `ops` (operator ids of `task`), artificial operators left out.
std::vector<PlanStep> PlanFromOperators(const Task& task, const std::vector<int>& ops);

// The IPC plan text: one step per line, then `; cost = N (unit cost)` or
// `; cost = N (general cost)`.
std::string FormatPlan(const std::vector<PlanStep>& plan, int64_t cost, bool unit_cost);

// Reads a plan in the IPC format: `(action arg ...)` per line, `;` comments,
// blank lines; also VAL's timed form `0.000: (action ...) [1]`. Names are
// lower-cased. INVALID_ARGUMENT names file, line and column.
absl::StatusOr<std::vector<PlanStep>> ParsePlan(std::string_view text, const std::string& file);

// Reads a plan file (NOT_FOUND when missing).
absl::StatusOr<std::vector<PlanStep>> LoadPlan(const std::string& path);

}  // namespace roar::planner
