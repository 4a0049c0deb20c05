// Helpers of the planner tests: reading the PDDL files of tests/data/pddl.
#pragma once

#include <string>

#include "roar/planner/parser.h"
#include "roar_testing_core.h"

namespace roar::planner {

// The path of a file in tests/data/pddl.
inline std::string DataFile(const std::string& name) {
  return std::string(ROAR_PDDL_DATA_DIR) + "/" + name;
}

// A parsed domain and problem of tests/data/pddl, kept together because the
// problem (and tasks ground from it) refer to the domain.
struct Instance {
  Domain domain;
  Problem problem;
};

// Loads `<family>-domain.pddl` and `<family>-<name>.pddl`; fails the test on errors.
inline Instance LoadInstance(const std::string& family, const std::string& name) {
  Instance out;
  auto d = LoadDomain(DataFile(family + "-domain.pddl"));
  EXPECT_TRUE(d.ok()) << d.status();
  if (!d.ok()) return out;
  out.domain = std::move(*d);
  auto p = LoadProblem(DataFile(family + "-" + name + ".pddl"), out.domain);
  EXPECT_TRUE(p.ok()) << p.status();
  if (p.ok()) out.problem = std::move(*p);
  return out;
}

}  // namespace roar::planner
