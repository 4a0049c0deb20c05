// Generators of PDDL problems of growing size (blocksworld, gripper,
// logistics, childsnack) for the planner's tests and benchmarks; the domains are the
// files in tests/data/pddl/.
#pragma once

#include <cstdint>
#include <string>

namespace roar::planner::testing {

// `n` blocks in random towers, to be rebuilt into other random towers
// (blocksworld-domain.pddl). The same seed gives the same problem.
std::string BlocksworldProblem(int n, uint32_t seed);

// `balls` balls from room A to room B (gripper-domain.pddl).
std::string GripperProblem(int balls);

// `cities` cities with `locations` places each (the first an airport), one
// truck per city, `airplanes` airplanes, `packages` packages with random
// start and goal places (logistics-domain.pddl).
std::string LogisticsProblem(int cities, int locations, int airplanes, int packages, uint32_t seed);

// `children` children waiting at 3 tables, 40 % of them allergic to gluten,
// one bread and one content portion per child (gluten-free ones for the
// allergic), 1.3 sandwiches per child and `trays` trays in the kitchen, as
// the IPC 2014 generator makes them (ipc/childsnack-domain.pddl).
std::string ChildsnackProblem(int children, int trays, uint32_t seed);

}  // namespace roar::planner::testing
