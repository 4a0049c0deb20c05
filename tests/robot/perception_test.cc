// The world as the planning state, on the real MuJoCo simulation: the salad scenario's mapping
// (robot/scenarios/salad/state.json) turns experiment 1's world into the problem's initial
// state; a cucumber on the floor disagrees with the problem, and says where it is; the goal is
// checked part by part; bad mapping files name the file and the field.
#include "roar/robot/perception.h"

#include <algorithm>

#include "roar/planner/parser.h"
#include "roar/robot/plan_execution.h"
#include "roar_testing.h"

namespace roar::robot {
namespace {
using roar::testing::SourcePath;

std::string SaladFile(const std::string& file) {
  return SourcePath("robot/scenarios/salad/" + file);
}

class Perception : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = planner::LoadDomain(SaladFile("domain.pddl"));
    ROAR_ASSERT_OK(d);
    domain_ = std::move(*d);
    auto p = planner::LoadProblem(SaladFile("problem.pddl"), domain_);
    ROAR_ASSERT_OK(p);
    problem_ = std::move(*p);
    auto m = LoadStateMapping(SaladFile("state.json"), domain_);
    ROAR_ASSERT_OK(m);
    mapping_ = std::move(*m);
  }

  std::unique_ptr<exec::ArmBackend> Arm(const std::string& scene_file) {
    auto scene = exec::LoadScene(SaladFile(scene_file));
    EXPECT_TRUE(scene.ok()) << scene.status();
    if (!scene.ok()) return nullptr;
    auto arm = exec::CreateArm("mujoco", *scene);
    EXPECT_TRUE(arm.ok()) << arm.status();
    return arm.ok() ? std::move(*arm) : nullptr;
  }

  static std::string Atoms(const PerceivedState& s) {
    std::string out;
    for (const auto& a : s.atoms) out += a.ToString() + " ";
    return out;
  }

  planner::Domain domain_;
  planner::Problem problem_;
  StateMapping mapping_;
};

TEST_F(Perception, Experiment1IsTheProblemsInitialState) {
  auto arm = Arm("experiment1.scene.json");
  ASSERT_NE(arm, nullptr);
  PerceivedState s = Perceive(*arm, mapping_);
  for (const NamedAtom& atom : std::vector<NamedAtom>{{"on", {"cucumber", "table"}},
                                                      {"on", {"board", "table"}},
                                                      {"on", {"bowl", "table"}},
                                                      {"on", {"bottle", "table"}},
                                                      {"on", {"knife", "table"}},
                                                      {"on", {"spoon", "table"}},
                                                      {"in", {"dressing", "bottle"}},
                                                      {"free", {"hand"}}}) {
    EXPECT_TRUE(s.Holds(atom)) << atom.ToString() << " not in " << Atoms(s);
  }
  EXPECT_FALSE(s.Holds({"on", {"dressing", "bottle"}})) << "inside, not on";
  EXPECT_FALSE(s.Holds({"cut", {"cucumber"}}));
  EXPECT_FALSE(s.Holds({"filled", {"bowl"}}));
  // Every atom the problem says of a perceived predicate holds in the world.
  for (const auto& d : CompareWithProblem(domain_, problem_, s, mapping_)) {
    EXPECT_FALSE(d.in_problem) << d.message;
  }
  // Grounded in the world, the problem's goal is false part by part as it should be.
  std::vector<std::string> names;
  for (const auto& n : arm->objects()) names.push_back(n);
  planner::Problem grounded = GroundInPerception(domain_, problem_, s, mapping_, names);
  auto goal = FalseGoalParts(domain_, grounded, grounded.init);
  EXPECT_EQ(goal, (std::vector<std::string>{"(cut cucumber)", "(in dressing bowl)",
                                            "(in cucumber bowl)", "(stirred bowl)"}));
}

TEST_F(Perception, ACucumberOnTheFloorDisagreesWithTheProblemAndIsOutOfReach) {
  auto arm = Arm("fault-floor-alone.scene.json");
  ASSERT_NE(arm, nullptr);
  PerceivedState s = Perceive(*arm, mapping_);
  EXPECT_FALSE(s.Holds({"on", {"cucumber", "table"}})) << Atoms(s);
  auto ds = CompareWithProblem(domain_, problem_, s, mapping_);
  auto it = std::find_if(ds.begin(), ds.end(), [](const StateDisagreement& d) {
    return d.in_problem && d.atom == NamedAtom{"on", {"cucumber", "table"}};
  });
  ASSERT_NE(it, ds.end());
  EXPECT_NE(it->message.find("problem says (on cucumber table); the scene has the cucumber on the "
                             "floor at (0.30, -0.90, 0.02)"),
            std::string::npos)
      << it->message;
  // Grounded in the world, the problem has no (on cucumber ...) any more.
  std::vector<std::string> names(arm->objects().begin(), arm->objects().end());
  planner::Problem grounded = GroundInPerception(domain_, problem_, s, mapping_, names);
  for (const auto& atom : grounded.init) {
    std::string text = planner::GroundAtomToString(domain_, grounded, atom);
    EXPECT_EQ(text.find("(on cucumber"), std::string::npos) << text;
  }
  // The arm cannot get there; the board on the table it can.
  std::string why = Unreachable(*arm, "cucumber");
  EXPECT_NE(why.find("out of reach"), std::string::npos) << why;
  EXPECT_EQ(Unreachable(*arm, "board"), "");
  EXPECT_EQ(Unreachable(*arm, "knife"), "");
}

TEST_F(Perception, AFarCucumberOnTheTableIsOnTheTableButOutOfReach) {
  auto arm = Arm("fault-out-of-reach-alone.scene.json");
  ASSERT_NE(arm, nullptr);
  PerceivedState s = Perceive(*arm, mapping_);
  EXPECT_TRUE(s.Holds({"on", {"cucumber", "table"}})) << Atoms(s);
  EXPECT_NE(Unreachable(*arm, "cucumber"), "");
}

TEST_F(Perception, BadMappingFilesNameTheFileAndTheField) {
  auto bad = [&](const std::string& text) {
    auto m = ParseStateMapping(text, "bad.json", domain_);
    EXPECT_FALSE(m.ok()) << text;
    return std::string(m.status().message());
  };
  EXPECT_NE(bad("{").find("bad.json: not JSON"), std::string::npos);
  EXPECT_NE(bad(R"({"predicates": {"onn": {"percept": "supported_by"}}})")
                .find("bad.json: predicates.onn: the domain salad has no predicate 'onn'"),
            std::string::npos);
  EXPECT_NE(bad(R"({"predicates": {"on": {"percept": "levitating"}}})")
                .find("predicates.on.percept: unknown percept 'levitating' (known: supported_by"),
            std::string::npos);
  EXPECT_NE(bad(R"({"predicates": {"free": {"percept": "inside"}}})")
                .find("predicates.free.percept: inside takes 2 objects, free takes 1"),
            std::string::npos);
  EXPECT_NE(bad(R"({"predicates": {"on": {"percept": "inside", "unless": "hand_empty"}}})")
                .find("predicates.on.unless"),
            std::string::npos);
  EXPECT_NE(bad(R"({"ground": {"height": -1}, "predicates": {}})").find("ground.height"),
            std::string::npos);
  EXPECT_EQ(LoadStateMapping("/nonexistent/state.json", domain_).status().code(),
            absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace roar::robot
