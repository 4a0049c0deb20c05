// The closed loop of `roar-robot run`: perceive the world into the planning state, plan with
// object substitution (Alg. 1) from it, execute with a reachability check before each step,
// and on a failed step classify the failure, re-perceive and recover — plan again from the
// current state (a retry when a grasp slipped), or, when an object or a tool did not do its
// part or is out of reach, treat it as missing so that ROAR's next substitute takes its place —
// for at most a bounded number of attempts; at the end the goal is checked against the world.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/robot/perception.h"
#include "roar/robot/plan_execution.h"
#include "roar/robot/substitution.h"

namespace roar::robot {

// An object of the scene the loop does not use, and why ("out of reach: ...", "did not work:
// ...", "displaced: ..."): substitution treats it as missing.
struct Exclusion {
  std::string object;
  std::string reason;
};

// One attempt: a plan from the world as perceived, and its execution.
struct Attempt {
  int number = 1;  // 1-based
  // Objects left out of this attempt's scene, and why.
  std::vector<Exclusion> excluded;
  // The problem file against the world (first attempt only).
  std::vector<StateDisagreement> disagreements;
  // Alg. 1 on the perceived state with the excluded objects missing.
  SubstitutionResult planning;
  bool has_plan = false;
  // Why there is no plan (when !has_plan).
  std::string explanation;
  // The plan executed, valid in the perceived state, and how it was obtained from Alg. 1's
  // ("valid in the perceived state" or "re-planned from the perceived state").
  std::vector<planner::PlanStep> plan;
  std::string grounding;
  // The steps executed (up to the failed one).
  std::vector<StepOutcome> steps;
  // The failure that ended it (kNone: every step held), and what the loop did about it.
  StepFailure failure;
  std::string recovery;
};

struct TaskResult;

// How the loop runs.
struct TaskOptions {
  SubstitutionOptions substitution;
  // Execution: the backend, fault injection, recording, hooks (on_start, on_step).
  PlanExecutionOptions execution;
  // Attempts (plans executed) at most; the loop gives up after the last one fails.
  int max_attempts = 3;
  // Called when an attempt has its plan (or found none), before it executes; and when it ended.
  std::function<void(const Attempt&)> on_plan;
  std::function<void(const Attempt&)> on_attempt_end;
  // Called at the end with the result and the arm, while the arm still exists (a video's
  // ending is rendered from it).
  std::function<void(const TaskResult&, exec::ArmBackend&)> on_end;
};

// The outcome of the task.
struct TaskResult {
  std::vector<Attempt> attempts;
  // Whether the last attempt executed every step of its plan, and whether the goal holds in
  // the world as perceived at the end (the effects of executed steps for predicates nobody
  // perceives); the goal's parts that are false ("(in cucumber bowl)").
  bool executed = false;
  bool goal_holds = false;
  std::vector<std::string> false_goal;
  // The goal checked, as PDDL over the objects finally used.
  std::string goal;
  // One line: "the goal holds after 2 attempts", "gave up after 3 attempts: ...", "no plan: ...".
  std::string account;
  // The world at the end.
  std::vector<exec::ObjectState> world;
  PerceivedState final_state;
  double wall_seconds = 0;
  double simulated_seconds = 0;
};

// Runs the task of `problem` (prototypical, without affordance facts) in the world of `scene`.
// Errors are for what prevents running at all (the backend cannot be built, ROAR unreachable);
// no plan, failed steps and a goal that does not hold are results.
absl::StatusOr<TaskResult> RunTask(const planner::Domain& domain,
                                   const std::vector<std::string>& affordances,
                                   const planner::Problem& problem, const exec::Scene& scene,
                                   const StateMapping& mapping, const exec::ActionLibrary& library,
                                   Client& client, const TaskOptions& options = {});

// Puts what the hand holds back down where its grasp point was (`grasp`), then lifts the hand:
// how a tool that did not work leaves the workspace to its substitute. OK if nothing is held.
absl::Status PutBack(exec::ArmBackend& arm, const exec::Vec3& grasp);

}  // namespace roar::robot
