// The world as the planner's state: what an arm backend perceives (poses, touching relations,
// what the gripper holds, what lies in a container) turned into the atoms of a PDDL domain's
// state predicates by a mapping that is part of the scenario's data (`state.json`, not code);
// the problem file compared with that state, and the goal checked against the measured world.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/exec/arm.h"
#include "roar/planner/ast.h"

namespace roar::robot {

// What the backend can tell about objects, by name (see README, "Closed-loop execution"):
//   supported_by(a, b)  a touches b and rests on b's top (a's bottom at most 2 cm below it);
//   on_ground(a)        a movable object whose bottom is within the ground height of the floor;
//   inside(a, c)        c is a container and at least half of a's parts lie inside it;
//   hand_empty(h)       h is the manipulator and holds nothing;
//   holding(h, o)       h is the manipulator and holds o;
//   in_pieces(a)        a is cuttable and in more than one piece;
//   contains_something(c)  something lies inside the container c.
enum class Percept {
  kSupportedBy,
  kOnGround,
  kInside,
  kHandEmpty,
  kHolding,
  kInPieces,
  kContainsSomething,
};

// One line of the mapping: a domain predicate holds exactly when a percept does (and the
// `unless` percept of the same arguments does not).
struct PredicateMapping {
  std::string predicate;  // lower case, as the domain declares it
  Percept percept = Percept::kSupportedBy;
  bool has_unless = false;
  Percept unless = Percept::kSupportedBy;
};

// A scenario's mapping from percepts to state predicates.
struct StateMapping {
  std::vector<PredicateMapping> predicates;
  // How the floor is named in reports ("the cucumber on the floor") and how high above it an
  // object's bottom may be to lie on it (m).
  std::string ground_name = "floor";
  double ground_height = 0.03;
  // Whether `predicate` (lower case) is perceived, i.e. comes from the world, not the problem.
  bool Perceives(const std::string& predicate) const;
};

// Reads a mapping file and checks it against `domain` (every predicate declared with the
// percept's arity). NOT_FOUND if unreadable; INVALID_ARGUMENT naming the file and the field.
absl::StatusOr<StateMapping> LoadStateMapping(const std::string& path,
                                              const planner::Domain& domain);
absl::StatusOr<StateMapping> ParseStateMapping(const std::string& text, const std::string& source,
                                               const planner::Domain& domain);

// One atom over object names, e.g. {"on", {"cucumber", "table"}}.
struct NamedAtom {
  std::string predicate;
  std::vector<std::string> args;
  std::string ToString() const;  // "(on cucumber table)"
  bool operator==(const NamedAtom&) const = default;
  auto operator<=>(const NamedAtom&) const = default;
};

// The world perceived now.
struct PerceivedState {
  // Atoms of the mapped predicates, over the backend's object names, sorted.
  std::vector<NamedAtom> atoms;
  // Per object, in the backend's order: a phrase saying where it is ("on the floor at (0.30,
  // -0.90, 0.02)", "resting on board", "inside bowl", "held by hand").
  std::vector<std::pair<std::string, std::string>> whereabouts;
  bool Holds(const NamedAtom& atom) const;
  // The whereabouts of `object`, or "not in the scene".
  std::string Where(const std::string& object) const;
};

// Reads the backend's world into the mapped atoms.
PerceivedState Perceive(const exec::ArmBackend& arm, const StateMapping& mapping);

// An atom of the problem's initial state that the world does not have (or the other way
// round), with a sentence for people: "problem says (on cucumber table); the scene has the
// cucumber on the floor at (0.30, -0.90, 0.02)".
struct StateDisagreement {
  NamedAtom atom;
  bool in_problem = true;  // the problem says it, the scene does not; false: the reverse
  std::string message;
};

// Compares the problem's initial atoms of perceived predicates with the world, for the
// problem's objects that the world holds (objects it lacks are substitution's business).
// Perceived atoms the problem lacks are reported only for the problem's objects.
std::vector<StateDisagreement> CompareWithProblem(const planner::Domain& domain,
                                                  const planner::Problem& problem,
                                                  const PerceivedState& perceived,
                                                  const StateMapping& mapping);

// `problem` with its initial atoms of perceived predicates replaced by the perceived ones, for
// every problem object the world holds; other atoms (affordances, predicates nobody perceives,
// objects absent from the world) stay. Perceived atoms naming objects the problem does not
// declare are left out.
planner::Problem GroundInPerception(const planner::Domain& domain, const planner::Problem& problem,
                                    const PerceivedState& perceived, const StateMapping& mapping,
                                    const std::vector<std::string>& world_objects);

// The goal checked against a state: each part of the goal's top-level conjunction that is
// false, as PDDL ("(in cucumber bowl)"); empty when the goal holds.
std::vector<std::string> FalseGoalParts(const planner::Domain& domain,
                                        const planner::Problem& problem,
                                        const std::vector<planner::GroundAtom>& state);

}  // namespace roar::robot
