// Executing a plan on the (simulated) arm, step by step through the FSM executor of the action
// library, and feeding the outcomes back to ROAR. Before each step every pose it needs is
// checked for reachability; a failed step is classified (unreachable, lost grasp, the world not
// as the step expects, an object or a tool that did not do its part). Only what a role of the
// action is to blame for becomes affordance evidence: a step that held records score 1 for the
// affordances it relied on (the affordance atoms of its operator's precondition), a tool that did
// not cut records 0 for that tool's affordance alone; kinematic failures are execution events.
// `roar-robot run` closes the loop around this (closed_loop.h).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/exec/action_library.h"
#include "roar/exec/arm.h"
#include "roar/exec/effects.h"
#include "roar/exec/executor.h"
#include "roar/exec/scene.h"
#include "roar/planner/ast.h"
#include "roar/planner/plan.h"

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
    const planner::Domain& domain, const std::vector<std::string>& affordances,
    const std::vector<PredicateDefinition>& predicates, const planner::PlanStep& step);

// Why a step failed (README, "Closed-loop execution").
enum class FailureKind {
  kNone,
  // Before moving: a pose the step needs is out of the arm's reach, or the arm would hit the
  // table there.
  kUnreachable,
  // The hand lost what it held (a grasp that slipped).
  kLostGrasp,
  // The world was not as the step's SEC begins, or changed while the step was not changing it
  // (approaching, retreating: something was pushed, the hand met something).
  kUnexpectedState,
  // An object did not behave as its role in the SEC expects while the step acted on it.
  kObjectFailed,
  // The tool (an object in a `with` role) did not do what the action needs of it (no cut).
  kToolFailed,
  // Anything else (no such action, the backend failed).
  kOther,
};

// "unreachable", "lost grasp", "unexpected state", "object failed", "tool failed", "other".
std::string_view FailureKindName(FailureKind kind);
// Whether a failure of this kind is the object's (or tool's) doing: it becomes evidence.
bool IsAffordanceFailure(FailureKind kind);

// A failed step, classified.
struct StepFailure {
  FailureKind kind = FailureKind::kNone;
  // The object to blame, when there is one (the unreachable object, the tool that did not cut,
  // the object the hand lost).
  std::string object;
  // One line: "the knife (primary) did not bring about primary-support (knife-board) T".
  std::string cause;
};

// Classifies the failure of `report` (an execution of an action of `library`); kNone when it
// succeeded. `relied` tells which objects are tools (their affordance's role is `with`).
StepFailure ClassifyFailure(const exec::ExecutionReport& report, const exec::ActionLibrary& library,
                            const std::vector<ReliedAffordance>& relied);

// The poses a step needs of `object`: above it and, for a graspable one, its grasp point; every
// one must be reachable (exec::ArmBackend::CheckReach). "" when all are, else why not ("out of
// reach: ..."). A backend that cannot tell passes.
std::string Unreachable(const exec::ArmBackend& arm, const std::string& object);

// What happened to one step of the plan.
struct StepOutcome {
  planner::PlanStep step;
  exec::ExecutionReport report;
  // 1-based: which attempt of the task (closed_loop.h) and which step of that attempt's plan.
  int attempt = 1;
  int index = 1;
  // Why it failed (kNone when it held); a step stopped by the pre-check never moved.
  StepFailure failure;
  // The affordances it relied on; those recorded in ROAR (all of them when it held, the blamed
  // object's when it failed because of that object, none for kinematic failures) and the score
  // recorded (1 held, 0 failed).
  std::vector<ReliedAffordance> relied;
  std::vector<ReliedAffordance> evidence;
  double recorded_score = 0;
  bool recorded = false;
  // The request id the evidence was recorded with: it names the run, the attempt, the step and
  // the action ("roar-robot run 3f2a... attempt 1 step 2/5 cut(cucumber,knife,board)"), and
  // ROAR stores it with each observation (provenance).
  std::string provenance;
  // Where the grasp point of each of the step's objects was when the step began (a tool that
  // did not work goes back there).
  std::vector<std::pair<std::string, exec::Vec3>> start_grasp;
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
  // Check before each step that every pose it needs is reachable (exec::ArmBackend::CheckReach).
  bool check_reach = true;
  // Names this run in the provenance of its observations ("" : a new id).
  std::string run_id;
  // The attempt the steps belong to (closed_loop.h).
  int attempt = 1;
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
  // The failure of the last step when not completed.
  StepFailure failure;
  // The world after the last step executed.
  std::vector<exec::ObjectState> world;
  double wall_seconds = 0;
  double simulated_seconds = 0;
};

// Builds the world of `scene` on a new arm and executes `plan` on it. Errors are for what
// prevents executing at all (the backend cannot be built, ROAR unreachable when recording, an
// affordance ROAR does not define); a failed step is a result (its report's status).
absl::StatusOr<PlanExecutionResult> ExecutePlan(const planner::Domain& domain,
                                                const std::vector<std::string>& affordances,
                                                const std::vector<planner::PlanStep>& plan,
                                                const exec::Scene& scene,
                                                const exec::ActionLibrary& library, Client* client,
                                                const PlanExecutionOptions& options = {});

// Executes `plan` on an arm that exists already (the world as earlier steps left it): what
// ExecutePlan does, for the closed loop, which executes several plans on one arm.
absl::StatusOr<PlanExecutionResult> ExecutePlanOn(
    exec::ArmBackend& arm, const planner::Domain& domain,
    const std::vector<std::string>& affordances, const std::vector<planner::PlanStep>& plan,
    const exec::ActionLibrary& library, Client* client, const PlanExecutionOptions& options = {});

// The library call of a plan step: `(cut cucumber knife board)` -> cut(cucumber,knife,board).
exec::ActionCall CallOf(const planner::PlanStep& step);

}  // namespace roar::robot
