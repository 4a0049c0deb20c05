// Executing a plan on the (simulated) arm, step by step through the FSM executor of the action
// library, and feeding the outcomes back to ROAR: after each step the affordances the step
// relied on (the affordance atoms of its operator's precondition) are recorded as `execution`
// observations through Observe, held -> score 1, failed -> score 0.
// `roar-robot run` plans with substitution (PlanWithSubstitution), then calls ExecutePlan.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/robot/exec/action_library.h"
#include "roar/robot/exec/arm.h"
#include "roar/robot/exec/effects.h"
#include "roar/robot/exec/executor.h"
#include "roar/robot/pddl/ast.h"
#include "roar/robot/pddl/plan.h"
#include "roar/robot/scene.h"

namespace roar {
class Client;
}

namespace roar::robot {

// One affordance a plan step relied on, as recorded in ROAR.
struct ReliedAffordance {
  std::string object;
  std::string predicate;  // ROAR's spelling, e.g. "cutWith"
  std::string action;     // ROAR's (action, role) of the predicate
  std::string role;
};

// A row of ROAR's predicate table: name -> (action, role).
struct PredicateDefinition {
  std::string name, action, role;
};

// The affordances `step` relies on: each positive precondition atom of its operator whose
// predicate is one of `affordances` (case-insensitive), with the step's argument filled in;
// (action, role) from `predicates`. INVALID_ARGUMENT for an action the domain lacks,
// FAILED_PRECONDITION for a predicate ROAR does not define.
absl::StatusOr<std::vector<ReliedAffordance>> ReliedAffordances(
    const pddl::Domain& domain, const std::vector<std::string>& affordances,
    const std::vector<PredicateDefinition>& predicates, const pddl::PlanStep& step);

// What happened to one step of the plan.
struct StepOutcome {
  pddl::PlanStep step;
  exec::ExecutionReport report;
  // The affordances it relied on, and the score recorded for them (1 held, 0 failed).
  std::vector<ReliedAffordance> relied;
  double recorded_score = 0;
  bool recorded = false;
  // Wall-clock seconds of the execution.
  double wall_seconds = 0;
  // Simulated seconds of the execution.
  double simulated_seconds = 0;
};

struct PlanExecutionOptions {
  // The arm backend and its options (fault injection through arm.disturbances).
  std::string backend = "mujoco";
  exec::ArmOptions arm;
  exec::ExecutorOptions executor;
  // Record an `execution` observation per step (needs a client).
  bool record = true;
  // Author of the observations.
  std::string author = "roar-robot";
  // Called with the arm before the first step (snapshots, inspection).
  std::function<void(exec::ArmBackend&)> on_start;
  // Called after each step with the arm as the step left it.
  std::function<void(const StepOutcome&, exec::ArmBackend&)> on_step;
};

// The outcome of executing a plan.
struct PlanExecutionResult {
  std::vector<StepOutcome> steps;
  // Whether every step reached ActionDone (execution stops at the first failed step).
  bool completed = false;
  // The world after the last step executed.
  std::vector<exec::ObjectState> world;
  double wall_seconds = 0;
  double simulated_seconds = 0;
};

// Builds the world of `scene` on a new arm and executes `plan` on it. Errors are for what
// prevents executing at all (the backend cannot be built, ROAR unreachable when recording, an
// affordance ROAR does not define); a failed step is a result (its report's status).
absl::StatusOr<PlanExecutionResult> ExecutePlan(const pddl::Domain& domain,
                                                const std::vector<std::string>& affordances,
                                                const std::vector<pddl::PlanStep>& plan,
                                                const Scene& scene,
                                                const exec::ActionLibrary& library, Client* client,
                                                const PlanExecutionOptions& options = {});

// The library call of a plan step: `(cut cucumber knife board)` -> cut(cucumber,knife,board).
exec::ActionCall CallOf(const pddl::PlanStep& step);

}  // namespace roar::robot
