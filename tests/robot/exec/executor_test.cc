// Tests of the FSM executor on the real MuJoCo simulation: pick and place, cut and stir with
// every SEC column observed; recognition of executions from randomised start poses by SEC
// similarity (confusion matrix); faults stopping the FSM in Error with the relations named.
#include "roar/robot/exec/executor.h"

#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "roar_testing.h"

namespace roar::robot::exec {
namespace {

const ActionLibrary& Library() {
  static const ActionLibrary* library = [] {
    auto lib = ActionLibrary::Load();
    EXPECT_TRUE(lib.ok()) << lib.status();
    return new ActionLibrary(*std::move(lib));
  }();
  return *library;
}

Scene LoadTestScene(const std::string& name) {
  auto scene = LoadScene(std::string(ROAR_EXEC_TEST_DATA) + "/" + name);
  EXPECT_TRUE(scene.ok()) << scene.status();
  return scene.ok() ? *scene : Scene();
}

SceneObject& Object(Scene& scene, const std::string& name) {
  for (auto& o : scene.objects) {
    if (o.name == name) return o;
  }
  ADD_FAILURE() << "no " << name;
  return scene.objects.front();
}

ExecutionReport RunAction(const Scene& scene, const std::string& action, ArmOptions options = {}) {
  auto arm = CreateArm("mujoco", scene, options);
  EXPECT_TRUE(arm.ok()) << arm.status();
  if (!arm.ok()) return {};
  auto call = ParseActionCall(action);
  EXPECT_TRUE(call.ok()) << call.status();
  Executor executor(Library(), **arm);
  return executor.Execute(*call);
}

std::string Columns(const ExecutionReport& r) {
  std::ostringstream s;
  for (const auto& c : r.columns) {
    s << c.column << " " << RelationsString(c.expected) << " " << RelationsString(c.observed)
      << (c.matched ? "" : " MISMATCH") << "\n";
  }
  return s.str() + r.status.ToString();
}

struct Case {
  const char* scene;
  const char* action;
  int columns;
};

class ExecutesAction : public ::testing::TestWithParam<Case> {};

TEST_P(ExecutesAction, WithEverySecColumnObserved) {
  const Case& c = GetParam();
  ExecutionReport r = RunAction(LoadTestScene(c.scene), c.action);
  ASSERT_TRUE(r.status.ok()) << Columns(r);
  EXPECT_EQ(r.final_state, FsmState::kActionDone);
  EXPECT_EQ(r.expected_sec.columns(), c.columns);
  ASSERT_EQ(static_cast<int>(r.columns.size()), c.columns) << Columns(r);
  for (int k = 0; k < c.columns; ++k) {
    EXPECT_EQ(r.columns[k].column, k + 1);
    EXPECT_TRUE(r.columns[k].matched) << Columns(r);
    EXPECT_TRUE(RelationsMatch(r.expected_sec.column(k), r.columns[k].observed)) << Columns(r);
  }
  EXPECT_TRUE(r.AllColumnsObserved());
  // The chain the simulation really went through is the library's.
  EXPECT_EQ(Recognize(r.ObservedSec(), Library())->action, r.call.name);
  // A few simulated seconds per action.
  EXPECT_LT(r.trajectory.back().time, 15.0);
}

// Test output names a case by its action.
void PrintTo(const Case& c, std::ostream* os) { *os << c.action; }

INSTANTIATE_TEST_SUITE_P(Library, ExecutesAction,
                         ::testing::Values(Case{"pick_place.scene.json",
                                                "pick_place(cucumber,hand,table,board)", 5},
                                           Case{"cut.scene.json", "cut(cucumber,knife,board)", 9},
                                           Case{"stir.scene.json", "stir(bowl,spoon)", 7}),
                         [](const auto& info) {
                           std::string action = info.param.action;
                           return action.substr(0, action.find('('));
                         });

// Scenes of the action with its objects moved at random (fixed seeds).
Scene Randomised(const std::string& action, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  auto shift = [](SceneObject& o, double dx, double dy) {
    o.pose.position[0] += dx;
    o.pose.position[1] += dy;
  };
  auto yaw = [](SceneObject& o, double a) {
    o.pose.orientation = {std::cos(a / 2), 0, 0, std::sin(a / 2)};
  };
  if (action == "pick_place") {
    Scene s = LoadTestScene("pick_place.scene.json");
    shift(Object(s, "cucumber"), 0.05 * u(rng), 0.04 * u(rng));
    yaw(Object(s, "cucumber"), M_PI / 2 + 0.45 * u(rng));
    shift(Object(s, "board"), 0.03 * u(rng), 0.03 * u(rng));
    return s;
  }
  if (action == "cut") {
    Scene s = LoadTestScene("cut.scene.json");
    double dx = 0.04 * u(rng), dy = 0.04 * u(rng);
    for (const char* n : {"board", "cucumber", "knife"}) shift(Object(s, n), dx, dy);
    shift(Object(s, "cucumber"), 0.015 * u(rng), 0.03 * u(rng));
    shift(Object(s, "knife"), 0.01 * u(rng), 0.02 * u(rng));
    return s;
  }
  Scene s = LoadTestScene("stir.scene.json");
  shift(Object(s, "bowl"), 0.04 * u(rng), 0.04 * u(rng));
  shift(Object(s, "spoon"), 0.03 * u(rng), 0.03 * u(rng));
  return s;
}

TEST(Recognition, ExecutionsFromRandomisedStartPosesAreRecognisedAsTheirAction) {
  const std::vector<std::pair<std::string, std::string>> actions = {
      {"pick_place", "pick_place(cucumber,hand,table,board)"},
      {"cut", "cut(cucumber,knife,board)"},
      {"stir", "stir(bowl,spoon)"}};
  constexpr int kRuns = 5;
  std::map<std::string, std::map<std::string, int>> confusion, raw_confusion;
  int raw_columns = 0;
  std::mt19937 rng(20260214);
  double own_total = 0, other_total = 0;
  for (const auto& [name, call] : actions) {
    for (int run = 0; run < kRuns; ++run) {
      Scene scene = Randomised(name, rng);
      ExecutionReport r = RunAction(scene, call);
      EXPECT_TRUE(r.status.ok()) << name << " run " << run << ": " << Columns(r);
      auto rec = Recognize(r.ObservedSec(), Library());
      ROAR_ASSERT_OK(rec);
      ++confusion[name][rec->action];
      // Without the chatter filter too: every flicker of a contact becomes a column.
      Sec raw = ExtractSec(r.graphs);
      auto raw_rec = Recognize(raw, Library());
      ROAR_ASSERT_OK(raw_rec);
      ++raw_confusion[name][raw_rec->action];
      raw_columns += raw.columns();
      double other = 0;
      for (const auto& [n, sim] : rec->scores) {
        if (n != name) other = std::max(other, sim.total);
      }
      for (const auto& [n, sim] : rec->scores) {
        if (n == name) own_total += sim.total;
      }
      other_total += other;
    }
  }
  std::ostringstream table;
  table << std::left << std::setw(18) << "true \\ recognised";
  for (const auto& [name, call] : actions) table << std::setw(12) << name;
  table << "\n";
  for (const auto& [name, call] : actions) {
    table << std::setw(18) << name;
    for (const auto& [other, c2] : actions) table << std::setw(12) << confusion[name][other];
    table << "\n";
  }
  int n = kRuns * static_cast<int>(actions.size());
  std::cout << "Confusion matrix (" << kRuns << " randomised executions per action):\n"
            << table.str() << "mean similarity to the true action " << own_total / n
            << ", to the best other action " << other_total / n << "\n"
            << "unfiltered extraction: mean " << static_cast<double>(raw_columns) / n
            << " columns, recognised correctly ";
  int raw_correct = 0;
  for (const auto& [name, call] : actions) raw_correct += raw_confusion[name][name];
  std::cout << raw_correct << "/" << n << "\n";
  EXPECT_EQ(raw_correct, n);
  RecordProperty("confusion", table.str());
  for (const auto& [name, call] : actions) {
    EXPECT_EQ(confusion[name][name], kRuns) << table.str();
  }
}

TEST(Faults, AnObjectPushedAwayBeforeTheGraspStopsTheFsmNamingTheRelations) {
  ArmOptions options;
  // A push across the cucumber's axis while the hand approaches: it rolls off the table.
  options.disturbances.push_back({"cucumber", {5, 0, 0}, 1.0, 0.15});
  ExecutionReport r = RunAction(LoadTestScene("pick_place.scene.json"),
                                "pick_place(cucumber,hand,table,board)", options);
  ASSERT_FALSE(r.status.ok());
  EXPECT_EQ(r.status.code(), absl::StatusCode::kAborted) << r.status;
  EXPECT_EQ(r.final_state, FsmState::kError);
  EXPECT_LE(r.error_column, 2) << r.status;
  EXPECT_FALSE(RelationsMatch(r.error_expected, r.error_observed));
  std::string m(r.status.message());
  EXPECT_NE(m.find("pick_place(cucumber,hand,table,board): column "), std::string::npos) << m;
  EXPECT_NE(m.find("expected"), std::string::npos) << m;
  EXPECT_NE(m.find("observed"), std::string::npos) << m;
  EXPECT_NE(m.find("primary-support (cucumber-table) expected T, observed N"), std::string::npos)
      << m;
}

TEST(Faults, ACucumberPushedOffTheBoardMidCutStopsTheFsm) {
  ArmOptions options;
  // While the knife is carried over, the cucumber is pushed off the board.
  options.disturbances.push_back({"cucumber", {6, 0, 0}, 3.2, 0.2});
  ExecutionReport r =
      RunAction(LoadTestScene("cut.scene.json"), "cut(cucumber,knife,board)", options);
  ASSERT_FALSE(r.status.ok()) << Columns(r);
  EXPECT_EQ(r.status.code(), absl::StatusCode::kAborted) << r.status;
  EXPECT_GE(r.error_column, 3) << r.status;
  std::string m(r.status.message());
  EXPECT_NE(m.find("secondary-support (cucumber-board) expected T, observed N"), std::string::npos)
      << m;
}

TEST(Faults, AKnifeFiveCentimetresOffTheBoardFailsInit) {
  Scene scene = LoadTestScene("cut.scene.json");
  // The board ends at y = 0.17; the knife (2 cm wide) lies on the table 5 cm beyond.
  SceneObject& knife = Object(scene, "knife");
  knife.pose.position = {0.45, 0.17 + 0.05 + 0.01, 0.415};
  ExecutionReport r = RunAction(scene, "cut(cucumber,knife,board)");
  ASSERT_FALSE(r.status.ok());
  EXPECT_EQ(r.status.code(), absl::StatusCode::kFailedPrecondition) << r.status;
  EXPECT_EQ(r.error_column, 1);
  EXPECT_EQ(RelationsString(r.error_expected), "NNNNTT");
  EXPECT_EQ(RelationsString(r.error_observed), "NNNNNT");
  EXPECT_NE(std::string(r.status.message())
                .find("cut(cucumber,knife,board): column 1 (Init): primary-support (knife-board) "
                      "expected T, observed N"),
            std::string::npos)
      << r.status;
  ASSERT_EQ(r.columns.size(), 1u);
  EXPECT_FALSE(r.columns[0].matched);
}

TEST(Executor, ChecksComponentsBeforeMoving) {
  Scene scene = LoadTestScene("pick_place.scene.json");
  ExecutionReport unknown = RunAction(scene, "juggle(cucumber)");
  EXPECT_EQ(unknown.status.code(), absl::StatusCode::kNotFound);
  EXPECT_NE(
      unknown.status.message().find("no action 'juggle' in the library (cut, pick_place, stir)"),
      std::string::npos)
      << unknown.status;
  ExecutionReport arity = RunAction(scene, "cut(cucumber,knife)");
  EXPECT_EQ(arity.status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(arity.status.message().find("cut takes 3 arguments (obj, with, on), got 2"),
            std::string::npos)
      << arity.status;
  ExecutionReport missing = RunAction(scene, "cut(cucumber,knife,board)");
  EXPECT_EQ(missing.status.code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status.message().find("the primary 'knife' is not in the scene"),
            std::string::npos)
      << missing.status;
  EXPECT_TRUE(missing.trajectory.empty());
  EXPECT_EQ(missing.events.back().state, FsmState::kError);
}

TEST(Executor, AStopRequestCancelsTheAction) {
  auto arm = CreateArm("mujoco", LoadTestScene("pick_place.scene.json"));
  ROAR_ASSERT_OK(arm);
  Executor executor(Library(), **arm);
  std::stop_source stop;
  stop.request_stop();
  ExecutionReport r =
      executor.Execute(*ParseActionCall("pick_place(cucumber,hand,table,board)"), stop.get_token());
  EXPECT_EQ(r.status.code(), absl::StatusCode::kCancelled) << r.status;
  EXPECT_EQ(r.final_state, FsmState::kError);
}

TEST(Executor, RunsOneStepOfAPlanAfterAnotherOnTheSameArm) {
  auto arm = CreateArm("mujoco", LoadTestScene("kitchen.scene.json"));
  ROAR_ASSERT_OK(arm);
  Executor executor(Library(), **arm);
  for (const char* step : {"cut(cucumber,knife,board)", "stir(bowl,spoon)"}) {
    ExecutionReport r = executor.Execute(*ParseActionCall(step));
    EXPECT_TRUE(r.status.ok()) << step << "\n" << Columns(r);
    EXPECT_TRUE(r.AllColumnsObserved()) << step;
  }
}

TEST(Executor, WritesTheTrajectoryAndTheEventLog) {
  ExecutionReport r =
      RunAction(LoadTestScene("pick_place.scene.json"), "pick_place(cucumber,hand,table,board)");
  ROAR_ASSERT_OK(r.status);
  std::string csv = TrajectoryCsv(r);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "time,column,primitive,x,y,z,qw,qx,qy,qz,target_x,target_y,target_z,gripper");
  EXPECT_EQ(static_cast<size_t>(std::count(csv.begin(), csv.end(), '\n')), r.trajectory.size() + 1);
  EXPECT_NE(csv.find(",1,approach,"), std::string::npos);
  EXPECT_NE(csv.find(",4,release,"), std::string::npos);

  auto log = nlohmann::json::parse(EventLogJson(r));
  EXPECT_EQ(log["action"], "pick_place(cucumber,hand,table,board)");
  EXPECT_EQ(log["ok"], true);
  EXPECT_EQ(log["state"], "ActionDone");
  EXPECT_EQ(log["roles"]["primary"], "cucumber");
  EXPECT_EQ(log["roles"]["support"], "table");
  EXPECT_EQ(log["expected_sec"]["manipulator-primary"], "NTTTN");
  EXPECT_EQ(log["columns"].size(), 5u);
  EXPECT_EQ(log["columns"][3]["observed"].get<std::string>().substr(0, 5), "TNNTN");
  std::vector<std::string> states;
  for (const auto& e : log["events"]) states.push_back(e["state"]);
  EXPECT_EQ(states.front(), "WaitForCommand");
  EXPECT_EQ(states[1], "CheckComponents");
  EXPECT_EQ(states[2], "Init");
  EXPECT_EQ(states[3], "GoToNextColumn");
  EXPECT_EQ(states[4], "SelectPrimitive");
  EXPECT_EQ(states[5], "ExecutePrimitive");
  EXPECT_EQ(states[6], "PrimitiveFinished");
  EXPECT_EQ(states.back(), "ActionDone");
}

}  // namespace
}  // namespace roar::robot::exec
