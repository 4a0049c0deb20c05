// The action library: for each action its SEC, the primitives that carry the scene from one SEC
// column to the next with their trajectory parameters, and the mapping of the planning
// operator's parameters to SEC roles. Loaded from data files (*.action.json).
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/exec/dmp.h"
#include "roar/exec/sec.h"

namespace roar::exec {

// What a primitive does: move the hand, grasp an object, release it, close the empty fingers
// (to push or poke with them), or wait.
enum class PrimitiveType { kMove, kGrasp, kRelease, kClose, kWait };

// What the relations must do while a primitive runs (k is the column being left):
// kStay: remain column k throughout (an approach before contact);
// kUntil: a guarded motion that stops as soon as column k+1 is observed, which it must reach;
// kThrough: runs whole; column k or k+1 meanwhile, column k+1 at the end;
// kAfter: runs once column k+1 holds (a retreat) and must keep it.
enum class Expect { kStay, kUntil, kThrough, kAfter };

// Where a move goes: a point of a role's object plus an offset (world axes).
struct GoalSpec {
  // Whose point: the manipulator means the hand's current position.
  Role role = Role::kManipulator;
  // "grasp", "top", "bottom", "center", "tool", "origin", "rim" (the point of the top's
  // inscribed circle nearest to what moves: where a board rests on a bowl), or the same of the
  // object's pose when the action began: "initial_grasp", "initial_tool", "initial_origin".
  std::string at = "origin";
  Vec3 offset{};
  // Metres along the object's long axis (its heading), added to the anchor: where along a
  // cucumber a slice goes.
  double along = 0;
  // Metres horizontally from the anchor towards what moves: the near rim of a bowl, seen from
  // where the board comes.
  double toward = 0;
  // Keep the current horizontal position and take only the height from the anchor.
  bool keep_xy = false;
  // The goal is for the functional point of the held object, not for the hand.
  bool carried = false;
};

// An orientation goal: the held object (or, with nothing held, the hand) turned to its
// orientation when the action began, then by `angle` radians about that orientation's `axis`
// (0: x, 1: y, 2: z); angle 0 levels it again. With `tool_down`, instead, the held object is
// turned the least that makes its tool axis point straight down (a knife held to stir like a
// spoon). The motion pivots about the carried point, so a bottle pours about its spout.
struct Tilt {
  int axis = 1;
  double angle = 0;
  bool tool_down = false;
};

// One primitive of a column transition.
struct Primitive {
  // Name in logs and trajectories ("approach", "slice").
  std::string name;
  PrimitiveType type = PrimitiveType::kMove;
  // What the relations must do while it runs.
  Expect expect = Expect::kThrough;
  // Moves: the goal, the DMP learned from the named demonstration, the duration (seconds) and,
  // if set, the role whose object's long axis the gripper turns to (grasping across it).
  GoalSpec goal;
  std::string demo;
  Dmp dmp = Dmp::Unforced(1.0);
  double duration = 1.0;
  std::optional<Role> align_to;
  std::optional<Tilt> tilt;
  // Grasp: the role whose object is grasped. Wait: `duration`.
  Role object = Role::kPrimary;
  // Until and through: seconds the next column must hold before it counts as reached (a
  // bottle is empty only when no drop has touched it for a while).
  double hold = 0;
  // Seconds a change of relations must persist, while this primitive runs, before it counts
  // (more than the executor's stable_steps: pieces bouncing as they land in a bowl).
  double debounce = 0;
  // Until and through: the relations may pass through other combinations meanwhile (pieces
  // sliding off a board land one by one or all at once); only the next column is required.
  bool transient = false;
  // Until and through: the role whose object must be in more pieces once the next column is
  // reached than when the primitive began (a slice through to the board parts the cucumber);
  // read from "parts": "secondary". Touching relations cannot tell a blade that cut from one
  // that slid past.
  std::optional<Role> parts;
};

// How the operator's parameters bind to SEC roles: a parameter's index, or the scene object of
// a category (the manipulator is the hand), or nothing (the role's rows are A).
struct RoleBinding {
  // Index of the operator parameter, or -1.
  int parameter = -1;
  // Category of the scene object, or "".
  std::string category;
  // Whether the role has an object at all.
  bool bound() const { return parameter >= 0 || !category.empty(); }
};

// The affordance an action relies on an operator parameter's object for, as ROAR knows it:
// the (action, role) cell and the planning predicate naming it, e.g. cut's `with` parameter:
// ("cut", "with", "cutWith"); pick_place's `obj`: ("pick place", "null", "PPObj").
struct AffordanceCell {
  std::string action;
  std::string role;
  std::string predicate;
};

// One action of the library.
struct ActionDefinition {
  // The operator's name ("cut").
  std::string name;
  // Names of the operator's parameters, in order ("obj", "with", "on").
  std::vector<std::string> parameters;
  // Binding of each role (indexed by Role).
  std::array<RoleBinding, kRoleCount> roles;
  // The action's SEC; its first column is the precondition of Init.
  Sec sec;
  // transitions[k] carries column k to column k+1 (0-based); one per column after the first.
  std::vector<std::vector<Primitive>> transitions;
  // Per parameter (same order), the affordance relied on; empty where none (the hand).
  std::vector<std::optional<AffordanceCell>> affordances;
  // The role (a container) whose contents count as part of it: the primary touching what lies
  // in it touches it (a spoon stirring the salad in a bowl). Read from "contents": "secondary".
  std::optional<Role> contents_role;
  // Where it was read from ("cut.action.json").
  std::string source;
};

// Parses one action file. Errors are INVALID_ARGUMENT "SOURCE: where: what".
absl::StatusOr<ActionDefinition> ParseAction(std::string_view text, const std::string& source);

// The actions, by name.
class ActionLibrary {
 public:
  // Loads every *.action.json of `dir`, or the files built into the program when `dir` is empty.
  static absl::StatusOr<ActionLibrary> Load(const std::string& dir = "");
  // Adds an action; ALREADY_EXISTS if its name is taken.
  absl::Status Add(ActionDefinition action);
  // The action named `name`, or nullptr.
  const ActionDefinition* Find(std::string_view name) const;
  // Every action, sorted by name.
  std::vector<const ActionDefinition*> actions() const;

 private:
  std::map<std::string, ActionDefinition, std::less<>> actions_;
};

// The directory of action files given by ROAR_ACTION_LIBRARY_DIR, or "" (the built-in files).
std::string ActionLibraryDirFromEnv();

// A planning action to execute, e.g. cut(cucumber,knife,board).
struct ActionCall {
  // Operator name and arguments (scene object names), in order.
  std::string name;
  std::vector<std::string> arguments;
  // "cut(cucumber,knife,board)".
  std::string ToString() const;
};

// Parses "name(arg, arg, ...)"; INVALID_ARGUMENT says what was expected where.
absl::StatusOr<ActionCall> ParseActionCall(std::string_view text);

// The best-matching library action for an observed SEC, with every action's similarity.
struct Recognition {
  // The recognised action and its similarity; `scores` holds every action's, by name order.
  std::string action;
  SecSimilarity similarity;
  std::vector<std::pair<std::string, SecSimilarity>> scores;
};
// Recognises `observed` as the library action whose SEC is most similar (CompareSecs); of
// equally similar ones, the one most similar with the roles as labelled. NOT_FOUND on an empty
// library.
absl::StatusOr<Recognition> Recognize(const Sec& observed, const ActionLibrary& library);

}  // namespace roar::exec
