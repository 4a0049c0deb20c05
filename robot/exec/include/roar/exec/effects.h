// What executions did to the world, measured from the backend's state: how many pieces an
// object is in, which parts of an object lie inside a container, and how a stirrer moved.
#pragma once

#include <string>
#include <vector>

#include "roar/exec/arm.h"
#include "roar/exec/executor.h"

namespace roar::exec {

// The parts of `contents` (pieces, drops; its body for a whole object) whose positions lie
// inside `container`: within the circle inscribed in its horizontal bounds, no lower than its
// bottom and at most 3 cm above its rim (a piece lying on others).
int PartsInside(const ObjectInfo& container, const ObjectInfo& contents);

// One object's state after executions: its pieces, and for a container what lies in it.
struct ObjectState {
  std::string name;
  int pieces = 1;
  Vec3 position{};
  // Objects with parts inside this one, and how many parts each.
  std::vector<std::pair<std::string, int>> contents;
};

// Every object of the arm's world except the hand, in the world's order.
std::vector<ObjectState> WorldState(const ArmBackend& arm);

// "cucumber: 4 pieces; bowl: holds cucumber 4, dressing 12" — objects in several pieces and
// containers holding something; "" when there is neither.
std::string DescribeWorld(const std::vector<ObjectState>& state);

// How the held tool moved during one primitive of an execution (by default "stir"), from the
// trajectory's tool points: the angle swept about the points' centroid, their mean distance
// from it and the time per revolution. A periodic motion sweeps at least one revolution.
struct StirringMeasure {
  double revolutions = 0;
  double radius = 0;  // metres
  double period = 0;  // seconds per revolution (0 without a whole one)
  double duration = 0;
  // Whether the stirrer touched the container (primary-secondary T, raw relations: the
  // contents count for stir) at every step of it, and at which share of its steps.
  bool touching_throughout = false;
  double touching_fraction = 0;
};
StirringMeasure MeasureStirring(const ExecutionReport& report,
                                const std::string& primitive = "stir");

}  // namespace roar::exec
