// Tests of the FSM executor on the real MuJoCo simulation: the nine actions of the library
// with every SEC column observed; recognition of executions from randomised start poses by SEC
// similarity (a row of the confusion matrix per action); faults stopping the FSM in Error with
// the relations named.
#include "roar/exec/executor.h"

#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "roar/exec/effects.h"
#include "roar_testing_core.h"

namespace roar::exec {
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

// Runs `action` on a new arm in the world of `scene`; `world` gets the world after it.
ExecutionReport RunAction(const Scene& scene, const std::string& action, ArmOptions options = {},
                          std::vector<ObjectState>* world = nullptr) {
  auto arm = CreateArm("mujoco", scene, options);
  EXPECT_TRUE(arm.ok()) << arm.status();
  if (!arm.ok()) return {};
  auto call = ParseActionCall(action);
  EXPECT_TRUE(call.ok()) << call.status();
  Executor executor(Library(), **arm);
  ExecutionReport r = executor.Execute(*call);
  if (world != nullptr) *world = WorldState(**arm);
  return r;
}

const ObjectState& StateOf(const std::vector<ObjectState>& world, const std::string& name) {
  for (const auto& o : world) {
    if (o.name == name) return o;
  }
  static const ObjectState none;
  ADD_FAILURE() << "no " << name << " in the world";
  return none;
}

int Holds(const std::vector<ObjectState>& world, const std::string& container,
          const std::string& contents) {
  for (const auto& [n, k] : StateOf(world, container).contents) {
    if (n == contents) return k;
  }
  return 0;
}

std::string Columns(const ExecutionReport& r) {
  std::ostringstream s;
  for (const auto& c : r.columns) {
    s << c.column << " " << RelationsString(c.expected) << " " << RelationsString(c.observed)
      << (c.matched ? "" : " MISMATCH") << "\n";
  }
  return s.str() + r.status.ToString();
}

// One action of the library with the scene it is tested in and how that scene is varied.
struct Case {
  const char* action;  // the call
  const char* scene;   // tests/data/exec/NAME, or a path under the source tree
  int columns;
  // Moves the scene's objects at random (uniform in [-1, 1] from `u`).
  std::function<void(Scene&, const std::function<double()>&)> vary;
  // Checks what the action did to the world (measured from the simulation state), if set.
  std::function<void(const ExecutionReport&, const std::vector<ObjectState>&)> effect;
};

void Shift(SceneObject& o, double dx, double dy) {
  o.pose.position[0] += dx;
  o.pose.position[1] += dy;
}
void Yaw(SceneObject& o, double a) {
  o.pose.orientation = {std::cos(a / 2), 0, 0, std::sin(a / 2)};
}

// Shifts every named object by the same random offset of at most `r` metres.
void ShiftTogether(Scene& s, std::initializer_list<const char*> names, double r,
                   const std::function<double()>& u) {
  double dx = r * u(), dy = r * u();
  for (const char* n : names) Shift(Object(s, n), dx, dy);
}

const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = {
      {"pick_place(cucumber,hand,table,board)", "pick_place.scene.json", 5,
       [](Scene& s, const auto& u) {
         Shift(Object(s, "cucumber"), 0.05 * u(), 0.04 * u());
         Yaw(Object(s, "cucumber"), M_PI / 2 + 0.45 * u());
         Shift(Object(s, "board"), 0.03 * u(), 0.03 * u());
       },
       [](const ExecutionReport&, const auto& w) {
         EXPECT_EQ(StateOf(w, "cucumber").pieces, 1);
       }},
      {"take_down(cup,hand,bucket,table)", "robot/scenarios/kitchen/take_down.scene.json", 5,
       [](Scene& s, const auto& u) {
         ShiftTogether(s, {"bucket", "cup"}, 0.04, u);
       },
       [](const ExecutionReport&, const auto& w) {
         EXPECT_EQ(Holds(w, "bucket", "cup"), 0) << DescribeWorld(w);
       }},
      {"pour(dressing,hand,bottle,bowl)", "robot/scenarios/kitchen/pour.scene.json", 5,
       [](Scene& s, const auto& u) {
         ShiftTogether(s, {"bottle", "dressing"}, 0.04, u);
         Shift(Object(s, "bowl"), 0.04 * u(), 0.04 * u());
       },
       [](const ExecutionReport&, const auto& w) {
         // The drops left the tilted bottle and lie in the bowl.
         int drops = StateOf(w, "dressing").pieces;
         EXPECT_GE(Holds(w, "bowl", "dressing"), drops / 2) << DescribeWorld(w);
         EXPECT_LE(Holds(w, "bottle", "dressing"), drops / 4) << DescribeWorld(w);
       }},
      {"put_in(cup,hand,table,bucket)", "robot/scenarios/kitchen/put_in.scene.json", 5,
       [](Scene& s, const auto& u) {
         Shift(Object(s, "cup"), 0.04 * u(), 0.04 * u());
         Shift(Object(s, "bucket"), 0.04 * u(), 0.04 * u());
       },
       [](const ExecutionReport&, const auto& w) {
         EXPECT_EQ(Holds(w, "bucket", "cup"), 1) << DescribeWorld(w);
       }},
      {"cut(cucumber,knife,board)", "cut.scene.json", 15,
       [](Scene& s, const auto& u) {
         ShiftTogether(s, {"board", "cucumber", "knife"}, 0.04, u);
         Shift(Object(s, "cucumber"), 0.015 * u(), 0.015 * u());
         Shift(Object(s, "knife"), 0.02 * u(), 0.02 * u());
       },
       [](const ExecutionReport&, const auto& w) {
         // Three slices through the welded segments: four pieces.
         EXPECT_EQ(StateOf(w, "cucumber").pieces, 4) << DescribeWorld(w);
       }},
      {"drop(cucumber,hand,board,bowl)", "robot/scenarios/kitchen/drop.scene.json", 6,
       [](Scene& s, const auto& u) {
         ShiftTogether(s, {"board", "cucumber"}, 0.03, u);
         Shift(Object(s, "bowl"), 0.04 * u(), 0.03 * u());
       },
       [](const ExecutionReport&, const auto& w) {
         // Tipping the board put every piece into the bowl.
         EXPECT_GE(StateOf(w, "cucumber").pieces, 2);
         EXPECT_EQ(Holds(w, "bowl", "cucumber"), StateOf(w, "cucumber").pieces) << DescribeWorld(w);
       }},
      {"stir(bowl,spoon)", "stir.scene.json", 7,
       [](Scene& s, const auto& u) {
         Shift(Object(s, "bowl"), 0.04 * u(), 0.04 * u());
         Shift(Object(s, "spoon"), 0.03 * u(), 0.03 * u());
       },
       [](const ExecutionReport& r, const auto&) {
         // A periodic motion inside the bowl, measured from the tool's simulated positions.
         StirringMeasure m = MeasureStirring(r);
         EXPECT_GE(m.revolutions, 1.0);
         EXPECT_GT(m.period, 0.0);
         EXPECT_GT(m.radius, 0.005);
         EXPECT_LT(m.radius, 0.1);
         EXPECT_GE(m.touching_fraction, 0.8);
       }},
      {"push(box,hand)", "robot/scenarios/kitchen/box.scene.json", 3,
       [](Scene& s, const auto& u) {
         Shift(Object(s, "box"), 0.05 * u(), 0.05 * u());
         Yaw(Object(s, "box"), 0.3 * u());
       },
       nullptr},
      {"poke(box,hand)", "robot/scenarios/kitchen/box.scene.json", 5,
       [](Scene& s, const auto& u) {
         Shift(Object(s, "box"), 0.05 * u(), 0.05 * u());
         Yaw(Object(s, "box"), 0.3 * u());
       },
       nullptr},
  };
  return cases;
}

Scene CaseScene(const Case& c) {
  std::string scene = c.scene;
  if (scene.find('/') == std::string::npos) return LoadTestScene(scene);
  auto loaded = LoadScene(roar::testing::SourcePath(scene));
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  return loaded.ok() ? *loaded : Scene();
}

std::string ActionName(const Case& c) {
  std::string action = c.action;
  return action.substr(0, action.find('('));
}

void ExpectEveryColumnObserved(const ExecutionReport& r, int columns) {
  ASSERT_TRUE(r.status.ok()) << Columns(r);
  EXPECT_EQ(r.final_state, FsmState::kActionDone);
  EXPECT_EQ(r.expected_sec.columns(), columns);
  ASSERT_EQ(static_cast<int>(r.columns.size()), columns) << Columns(r);
  for (int k = 0; k < columns; ++k) {
    EXPECT_EQ(r.columns[k].column, k + 1);
    EXPECT_TRUE(r.columns[k].matched) << Columns(r);
    EXPECT_TRUE(RelationsMatch(r.expected_sec.column(k), r.columns[k].observed)) << Columns(r);
  }
  EXPECT_TRUE(r.AllColumnsObserved());
}

class ExecutesAction : public ::testing::TestWithParam<Case> {};

TEST_P(ExecutesAction, WithEverySecColumnObserved) {
  const Case& c = GetParam();
  std::vector<ObjectState> world;
  ExecutionReport r = RunAction(CaseScene(c), c.action, {}, &world);
  ExpectEveryColumnObserved(r, c.columns);
  if (c.effect) c.effect(r, world);
  // The chain the simulation really went through is the library's.
  EXPECT_EQ(Recognize(r.ObservedSec(), Library())->action, r.call.name);
  // A few simulated seconds per action.
  EXPECT_LT(r.trajectory.back().time, 20.0);
}

// Recognition of executions from 5 randomised start poses (fixed seeds): each observed SEC
// (extracted from the contact graphs of every control step) is recognised as the most similar
// library action. Each case prints its row of the confusion matrix ("confusion: ...").
class RecognisesAction : public ::testing::TestWithParam<Case> {};

TEST_P(RecognisesAction, FromFiveRandomisedStartPoses) {
  const Case& c = GetParam();
  std::string name = ActionName(c);
  constexpr int kRuns = 5;
  std::mt19937 rng(20260214 + std::hash<std::string>()(name) % 1000);
  std::uniform_real_distribution<double> dist(-1, 1);
  std::function<double()> u = [&] { return dist(rng); };
  std::map<std::string, int> row, raw_row;
  double own = 0, other = 0;
  for (int run = 0; run < kRuns; ++run) {
    Scene scene = CaseScene(c);
    c.vary(scene, u);
    ExecutionReport r = RunAction(scene, c.action);
    SCOPED_TRACE(name + " run " + std::to_string(run));
    ExpectEveryColumnObserved(r, c.columns);
    auto rec = Recognize(r.ObservedSec(), Library());
    ROAR_ASSERT_OK(rec);
    ++row[rec->action];
    // Without the chatter filter too: every flicker of a contact becomes a column.
    auto raw = Recognize(ExtractSec(r.graphs), Library());
    ROAR_ASSERT_OK(raw);
    ++raw_row[raw->action];
    double best_other = 0;
    for (const auto& [n, sim] : rec->scores) {
      if (n == name) own += sim.total / kRuns;
      if (n != name) best_other = std::max(best_other, sim.total);
    }
    other += best_other / kRuns;
  }
  std::ostringstream line;
  line << "confusion: " << name << ":";
  for (const auto* a : Library().actions()) line << " " << a->name << "=" << row[a->name];
  line << " | unfiltered " << raw_row[name] << "/" << kRuns << " | mean similarity to " << name
       << " " << std::setprecision(3) << own << ", to the best other action " << other;
  std::cout << line.str() << "\n";
  RecordProperty("confusion", line.str());
  // Unfiltered extraction is reported, not required: drops of dressing bounce in and out of
  // contact with the bowl for a few milliseconds at a time.
  EXPECT_EQ(row[name], kRuns) << line.str();
}

// Test output names a case by its action.
void PrintTo(const Case& c, std::ostream* os) { *os << c.action; }

INSTANTIATE_TEST_SUITE_P(Library, ExecutesAction, ::testing::ValuesIn(Cases()),
                         [](const auto& info) { return ActionName(info.param); });
INSTANTIATE_TEST_SUITE_P(Library, RecognisesAction, ::testing::ValuesIn(Cases()),
                         [](const auto& info) { return ActionName(info.param); });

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
  options.disturbances.push_back({"cucumber", {6, 0, 0}, 3.8, 0.2});
  ExecutionReport r =
      RunAction(LoadTestScene("cut.scene.json"), "cut(cucumber,knife,board)", options);
  ASSERT_FALSE(r.status.ok()) << Columns(r);
  EXPECT_EQ(r.status.code(), absl::StatusCode::kAborted) << r.status;
  EXPECT_GE(r.error_column, 2) << r.status;
  std::string m(r.status.message());
  EXPECT_NE(m.find("secondary-support (cucumber-board) expected T, observed N"), std::string::npos)
      << m;
}

TEST(Faults, AKnifeLeftOnTheBoardFailsInit) {
  Scene scene = LoadTestScene("cut.scene.json");
  // The knife is taken from the table; here it lies on the board, standing on its edge.
  SceneObject& knife = Object(scene, "knife");
  knife.pose.position = {0.45, 0.12, 0.435};
  ExecutionReport r = RunAction(scene, "cut(cucumber,knife,board)");
  ASSERT_FALSE(r.status.ok());
  EXPECT_EQ(r.status.code(), absl::StatusCode::kFailedPrecondition) << r.status;
  EXPECT_EQ(r.error_column, 1);
  EXPECT_EQ(RelationsString(r.error_expected), "NNNNNT");
  EXPECT_EQ(RelationsString(r.error_observed), "NNNNTT");
  EXPECT_NE(std::string(r.status.message())
                .find("cut(cucumber,knife,board): column 1 (Init): primary-support (knife-board) "
                      "expected N, observed T"),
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
      unknown.status.message().find("no action 'juggle' in the library (cut, drop, pick_place, "
                                    "poke, pour, push, put_in, stir, take_down)"),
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
            "time,column,primitive,x,y,z,qw,qx,qy,qz,target_x,target_y,target_z,gripper,tool_x,"
            "tool_y,tool_z");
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
}  // namespace roar::exec
