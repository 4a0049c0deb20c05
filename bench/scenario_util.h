// What the benchmarks that run a robot scenario against a real server share: an embedded
// server started in a fresh directory, the scenario's knowledge imported, its domain and
// problem loaded.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/planner/ast.h"
#include "roar/server/server.h"

namespace roar::bench {

// Starts a server on a free loopback port with its embedded cluster in `dir` (wiped first).
absl::StatusOr<std::unique_ptr<server::Server>> StartServer(const std::string& dir);

// Stores `scenario`/knowledge.csv (object, action, role, predicate, score, source) as
// `roar import` would, and returns once the server answers for the spoon.
absl::Status ImportKnowledge(Client& client, const std::string& scenario);

// A scenario's planning task: `scenario`/domain.pddl, problem.pddl and the domain's declared
// affordance predicates.
struct ScenarioTask {
  roar::planner::Domain domain;
  roar::planner::Problem problem;
  std::vector<std::string> affordances;
};

// Loads the planning task of `scenario`; the error names the file that failed.
absl::StatusOr<ScenarioTask> LoadScenarioTask(const std::string& scenario);

}  // namespace roar::bench
