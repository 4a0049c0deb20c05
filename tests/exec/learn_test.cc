// Learning an action from a demonstration (tests/data/exec/place_in.demo.json, recorded with
// `roar-robot exec --demo-out` from put_in on the simulated arm): SEC extraction, segmentation
// at the columns, one DMP per segment; the new action executes in the real simulation from
// other start poses; bad demonstrations are rejected naming the file and the place.
#include "roar/exec/learn.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "roar/exec/effects.h"
#include "roar_testing_core.h"

namespace roar::exec {
namespace {

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::string kDemo = std::string(ROAR_EXEC_TEST_DATA) + "/place_in.demo.json";

Scene PutInScene(double dx, double dy) {
  auto scene = LoadScene(roar::testing::SourcePath("robot/scenarios/kitchen/put_in.scene.json"));
  EXPECT_TRUE(scene.ok()) << scene.status();
  for (auto& o : scene->objects) {
    if (o.name == "cup" || o.name == "bucket") {
      o.pose.position[0] += o.name == "cup" ? dx : -dx;
      o.pose.position[1] += dy;
    }
  }
  return *scene;
}

TEST(LearnAction, ExtractsTheSecAndOneDmpPerSegment) {
  auto learned = LearnAction(Read(kDemo), kDemo);
  ROAR_ASSERT_OK(learned);
  const ActionDefinition& a = learned->action;
  EXPECT_EQ(a.name, "place_in");
  EXPECT_EQ(a.parameters, (std::vector<std::string>{"obj", "hand", "from", "to"}));
  // The demonstration's relation sequence: grasp, lift off the table, release, fall in.
  ASSERT_EQ(a.sec.columns(), 5);
  EXPECT_EQ(a.sec.RowString(0), "NTTNN");  // manipulator-primary
  EXPECT_EQ(a.sec.RowString(3), "NNNNT");  // primary-secondary
  EXPECT_EQ(a.sec.RowString(4), "TTNNN");  // primary-support
  ASSERT_EQ(a.transitions.size(), 4u);
  ASSERT_EQ(learned->column_times.size(), 5u);
  for (size_t k = 1; k < learned->column_times.size(); ++k) {
    EXPECT_GT(learned->column_times[k], learned->column_times[k - 1]);
  }
  // Column 2 is reached by a move to the cup and a grasp; column 4 by a release.
  EXPECT_EQ(a.transitions[0].front().type, PrimitiveType::kMove);
  EXPECT_EQ(a.transitions[0].front().goal.role, Role::kPrimary);
  EXPECT_EQ(a.transitions[0].back().type, PrimitiveType::kGrasp);
  EXPECT_EQ(a.transitions[2].back().type, PrimitiveType::kRelease);
  // Each move has its own demonstration, fitted as a DMP of the segment's duration.
  auto doc = nlohmann::json::parse(learned->json);
  int moves = 0;
  for (const auto& t : doc["transitions"]) {
    for (const auto& p : t["primitives"]) moves += p["type"] == "move" ? 1 : 0;
  }
  EXPECT_EQ(static_cast<int>(doc["demos"].size()), moves);
  EXPECT_GE(moves, 4);
  EXPECT_NEAR(a.transitions[0].front().dmp.demo_duration(),
              a.transitions[0].front().duration, 0.05);
  // The learned action file reads back as the same action.
  auto again = ParseAction(learned->json, "place_in.action.json");
  ROAR_ASSERT_OK(again);
  EXPECT_EQ(again->sec, a.sec);
  EXPECT_EQ(again->affordances[0]->predicate, "PIObj");
}

TEST(LearnAction, TheNewActionExecutesFromOtherStartPoses) {
  auto learned = LearnAction(Read(kDemo), kDemo);
  ROAR_ASSERT_OK(learned);
  auto library = ActionLibrary::Load();
  ROAR_ASSERT_OK(library);
  ROAR_ASSERT_OK(library->Add(learned->action));
  for (auto [dx, dy] : {std::pair{0.0, 0.0}, std::pair{0.03, -0.03}, std::pair{-0.02, 0.04}}) {
    SCOPED_TRACE(::testing::Message() << "shifted " << dx << ", " << dy);
    auto arm = CreateArm("mujoco", PutInScene(dx, dy));
    ROAR_ASSERT_OK(arm);
    Executor executor(*library, **arm);
    ExecutionReport r = executor.Execute(*ParseActionCall("place_in(cup,hand,table,bucket)"));
    ASSERT_TRUE(r.status.ok()) << r.status;
    EXPECT_TRUE(r.AllColumnsObserved());
    EXPECT_EQ(r.final_state, FsmState::kActionDone);
    // The cup ends in the bucket; the execution is recognised as a put-in (the same chain).
    bool in_bucket = false;
    for (const auto& o : WorldState(**arm)) {
      if (o.name != "bucket") continue;
      for (const auto& [n, k] : o.contents) in_bucket = in_bucket || (n == "cup" && k == 1);
    }
    EXPECT_TRUE(in_bucket) << DescribeWorld(WorldState(**arm));
    auto rec = Recognize(r.ObservedSec(), *library);
    ROAR_ASSERT_OK(rec);
    EXPECT_TRUE(rec->action == "place_in" || rec->action == "put_in") << rec->action;
  }
}

TEST(LearnAction, ABadDemonstrationNamesTheFileAndThePlace) {
  auto not_json = LearnAction("{\n  \"action\": \"x\",\n  oops\n}", "bad.demo.json");
  EXPECT_EQ(not_json.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(not_json.status().message().find("bad.demo.json:3:"), std::string::npos)
      << not_json.status();

  auto doc = nlohmann::json::parse(Read(kDemo));
  doc["relations"][1]["relations"] = "TNXNTT";
  auto bad_relation = LearnAction(doc.dump(), "d.json");
  EXPECT_NE(bad_relation.status().message().find("d.json: relations[1].relations: 'X' at 3"),
            std::string::npos)
      << bad_relation.status();

  doc = nlohmann::json::parse(Read(kDemo));
  doc["relations"] = nlohmann::json::array({{{"time", 0.0}, {"relations", "NNNNTT"}}});
  auto constant = LearnAction(doc.dump(), "d.json");
  EXPECT_NE(constant.status().message().find("never change"), std::string::npos)
      << constant.status();

  doc = nlohmann::json::parse(Read(kDemo));
  doc.erase("trajectory");
  auto no_trajectory = LearnAction(doc.dump(), "d.json");
  EXPECT_NE(no_trajectory.status().message().find("missing \"trajectory\""), std::string::npos)
      << no_trajectory.status();
}

TEST(LearnActionCommand, WritesTheActionFileAndExecutesIt) {
  roar::testing::TempDir dir;
  auto r = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "learn-action", "--demo", kDemo, "--out", dir.path().string(), "--scene",
       roar::testing::SourcePath("robot/scenarios/kitchen/put_in.scene.json"), "--call",
       "place_in(cup,hand,table,bucket)"},
      std::chrono::seconds(120));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("ActionDone: all 5 columns observed"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("learned place_in(obj, hand, from, to): 5 SEC columns"), std::string::npos)
      << r.err;
  auto written = ParseAction(Read((dir.path() / "place_in.action.json").string()), "place_in.action.json");
  ROAR_ASSERT_OK(written);

  auto help = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "learn-action", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--demo"), std::string::npos);
  auto missing = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "learn-action", "--demo", (dir.path() / "none.demo.json").string()});
  EXPECT_EQ(missing.exit_code, 3);
  EXPECT_NE(missing.err.find("none.demo.json"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace roar::exec
