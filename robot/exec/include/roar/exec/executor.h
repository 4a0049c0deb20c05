// The FSM executor of the action library (paper, Sec. II-C, after Aein et al. 2013): runs one
// planning action on an arm backend, column by column of its SEC, checking after every control
// step that the observed touching relations are the ones expected.
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "roar/exec/action_library.h"
#include "roar/exec/arm.h"
#include "roar/exec/sec.h"

namespace roar::exec {

// States of the executor's finite state machine.
enum class FsmState {
  kWaitForCommand,
  kCheckComponents,
  kInit,
  kGoToNextColumn,
  kSelectPrimitive,
  kExecutePrimitive,
  kPrimitiveFinished,
  kActionDone,
  kError,
};

// "WaitForCommand", "CheckComponents", ... as in the action-library paper.
std::string_view FsmStateName(FsmState state);

// One entry of the event log: the FSM entered `state` at `time` (simulated seconds).
struct ExecutionEvent {
  double time = 0;
  FsmState state = FsmState::kWaitForCommand;
  // SEC column (1-based; 0 before Init) and primitive concerned, if any.
  int column = 0;
  std::string primitive;
  std::string detail;
};

// A SEC column as expected and as observed when the executor reached it (or failed on it).
struct ColumnObservation {
  int column = 0;  // 1-based
  Relations expected{};
  Relations observed{};
  double time = 0;
  bool matched = false;
};

// One control step of the trajectory.
struct TrajectoryRow {
  double time = 0;
  int column = 0;  // the column being left (1-based)
  std::string primitive;
  Pose hand;           // measured tool centre point
  Vec3 target{};       // commanded tool centre point
  double gripper = 0;  // finger opening (m)
  Vec3 tool{};         // functional point of the held object (the tool centre point if none)
};

// What happened when an action was executed.
struct ExecutionReport {
  // The action executed.
  ActionCall call;
  // The scene object bound to each role ("" if the action has no such role).
  std::array<std::string, kRoleCount> roles;
  // OK, or the error that stopped the FSM: NOT_FOUND / INVALID_ARGUMENT from CheckComponents,
  // FAILED_PRECONDITION from Init, ABORTED for relations that changed unexpectedly or were not
  // reached, CANCELLED when stopped. The message names the action, the column, the primitive
  // and the expected and observed relations.
  absl::Status status;
  // The state the FSM ended in: ActionDone or Error.
  FsmState final_state = FsmState::kWaitForCommand;
  // For FSM errors on relations: the column (1-based) and the relations expected and observed.
  int error_column = 0;
  Relations error_expected{}, error_observed{};
  // For an error because a primitive's `parts` role did not come apart: that role.
  std::optional<Role> unparted;
  // The library's SEC of the action.
  Sec expected_sec;
  // Each column reached (or failed on), in order; the event log; one row per control step.
  std::vector<ColumnObservation> columns;
  std::vector<ExecutionEvent> events;
  std::vector<TrajectoryRow> trajectory;
  // The role relations at every control step (raw, before debouncing).
  std::vector<ContactGraph> graphs;

  // The SEC extracted from `graphs`: changes lasting under 30 ms are ignored, and so are
  // changes that revert within 100 ms (contact chatter, pieces bouncing as they land).
  Sec ObservedSec() const;
  // Whether every column of the expected SEC was observed.
  bool AllColumnsObserved() const;
};

// Where an execution is after a control step: what a video caption shows.
struct StepProgress {
  // Simulated seconds.
  double time = 0;
  // The SEC column being left (1-based) and the number of columns of the action's SEC.
  int column = 0;
  int columns = 0;
  // The primitive running ("" between primitives).
  std::string_view primitive;
};

// Tuning of the executor.
struct ExecutorOptions {
  // Control steps a change of relations must persist before it counts (contact chatter).
  int stable_steps = 3;
  // Seconds a primitive that ended may wait for its expected relations to appear.
  double settle_timeout = 0.5;
  // Called whenever a SEC column is reached (or failed on), with the arm as it is then: where
  // snapshots are taken.
  std::function<void(const ColumnObservation&)> on_column;
  // Called after every control step, with the arm as it is then: where videos take frames.
  std::function<void(const StepProgress&)> on_control_step;
};

// Executes planning actions with an action library on an arm; reusable for every step of a
// plan (the arm keeps its state between actions).
class Executor {
 public:
  Executor(const ActionLibrary& library, ArmBackend& arm, ExecutorOptions options = {});

  // Runs one action through the FSM and reports it; never throws.
  ExecutionReport Execute(const ActionCall& call, std::stop_token stop = {});

 private:
  const ActionLibrary& library_;
  ArmBackend& arm_;
  ExecutorOptions options_;
};

// The trajectory as CSV: a header line, then one line per control step:
// time,column,primitive,x,y,z,qw,qx,qy,qz,target_x,target_y,target_z,gripper,tool_x,tool_y,tool_z
std::string TrajectoryCsv(const ExecutionReport& report);
// The event log as JSON: the action, roles, status, the expected and observed SECs, the
// columns (expected, observed, time) and the FSM events.
std::string EventLogJson(const ExecutionReport& report);

}  // namespace roar::exec
