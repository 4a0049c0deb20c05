// Learning a library action from a demonstration (paper, Sec. II-C): the demonstration is a
// time-stamped sequence of the role pairs' touching relations plus the manipulator's trajectory
// (position and finger opening). The SEC is extracted from the relations, the trajectory is cut
// at the SEC's columns, and each segment becomes a primitive whose DMP is fitted to the segment
// and whose goal is the segment's end relative to the object of the role the segment reaches.
//
// A demonstration file (JSON):
//   {"action": "stack", "parameters": ["obj", "hand", "from", "to"],
//    "roles": {"manipulator": "hand", "primary": "obj", "secondary": "to", "support": "from"},
//    "affordances": {...},                                     (optional, as in action files)
//    "objects": {"primary": [x, y, z], "secondary": [x, y, z], ...},  (origins at the start)
//    "relations": [{"time": 0.0, "relations": "NNNNTN"}, ...],  (row order of the SEC rows)
//    "trajectory": [[t, x, y, z, gripper], ...]}                (the tool centre point, metres)
// `roar-robot exec --demo-out FILE` records one from an execution.
#pragma once

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "roar/exec/action_library.h"
#include "roar/exec/arm.h"
#include "roar/exec/executor.h"

namespace roar::exec {

// What was learned: the action (parsed, ready for ActionLibrary::Add) and its action file.
struct LearnedAction {
  ActionDefinition action;
  std::string json;  // a *.action.json document
  // Seconds at which each SEC column began in the demonstration.
  std::vector<double> column_times;
};

// Learns an action from a demonstration document; `source` names it in errors, which are
// INVALID_ARGUMENT "SOURCE: where: what" (e.g. "demo.json: relations[3].relations: ...").
absl::StatusOr<LearnedAction> LearnAction(std::string_view demo_text, const std::string& source,
                                          double min_duration = 0.03);

// A demonstration document recorded from an execution: its relations (changes only), its
// trajectory (every `stride`-th control step) and the role objects' origins at the start
// (`start_origins[role]`, from the arm before the execution), named `name`.
std::string DemonstrationJson(const ExecutionReport& report, const ActionDefinition& action,
                              const std::array<Vec3, kRoleCount>& start_origins,
                              const std::string& name, int stride = 10);

}  // namespace roar::exec
