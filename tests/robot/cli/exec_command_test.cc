// Tests of `roar-robot exec`: the columns it prints, the files it writes, its exit codes.
#include <filesystem>
#include <fstream>
#include <sstream>

#include "roar_testing_core.h"

namespace roar::robot {
namespace {

std::string Read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Data(const std::string& name) { return std::string(ROAR_EXEC_TEST_DATA) + "/" + name; }

TEST(ExecCommand, RunsAnActionPrintsEveryColumnAndWritesTrajectoryAndEventLog) {
  roar::testing::TempDir dir;
  auto csv = dir.path() / "cut.csv", events = dir.path() / "cut.json";
  auto r = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "exec", "--scene", Data("cut.scene.json"),
                                      "--action", "cut(cucumber,knife,board)", "--trajectory",
                                      csv.string(), "--events", events.string()});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("cut(cucumber,knife,board): manipulator=hand primary=knife "
                       "secondary=cucumber support=board"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("column  time(s)  expected  observed"), std::string::npos) << r.out;
  for (int c = 1; c <= 15; ++c) {
    std::string column = std::to_string(c);
    column.resize(8, ' ');
    EXPECT_NE(r.out.find("\n" + column), std::string::npos) << r.out;
  }
  EXPECT_EQ(r.out.find("MISMATCH"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ActionDone: all 15 columns observed"), std::string::npos) << r.out;
  // Three slices through to the board part the cucumber's four segments.
  EXPECT_NE(r.out.find("world: cucumber: 4 pieces"), std::string::npos) << r.out;
  std::string trajectory = Read(csv);
  EXPECT_EQ(trajectory.rfind("time,column,primitive,", 0), 0u);
  EXPECT_NE(trajectory.find(",slice,"), std::string::npos);
  std::string log = Read(events);
  EXPECT_NE(log.find("\"action\": \"cut(cucumber,knife,board)\""), std::string::npos) << log;
  EXPECT_NE(log.find("\"state\": \"ActionDone\""), std::string::npos);
}

TEST(ExecCommand, AFaultExitsOneAndNamesTheRelations) {
  roar::testing::TempDir dir;
  auto r = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "exec", "--scene", Data("pick_place.scene.json"), "--action",
       "pick_place(cucumber,hand,table,board)", "--push", "cucumber:5,0,0@1.0+0.15", "--trajectory",
       (dir.path() / "t.csv").string(), "--events", (dir.path() / "e.json").string()});
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("Error: pick_place(cucumber,hand,table,board): column"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("expected T, observed N"), std::string::npos) << r.out;
  EXPECT_NE(Read(dir.path() / "e.json").find("\"expected\": \"NNNNT*\""), std::string::npos);
}

TEST(ExecCommand, UsageAndLookupErrors) {
  auto help = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "exec", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--scene"), std::string::npos);
  EXPECT_NE(help.out.find("--push"), std::string::npos);
  EXPECT_EQ(
      roar::testing::RunCommand({ROAR_ROBOT_BINARY, "exec", "--action", "cut(a,b,c)"}).exit_code,
      2);
  EXPECT_EQ(roar::testing::RunCommand(
                {ROAR_ROBOT_BINARY, "exec", "--scene", Data("cut.scene.json"), "--action", "cut"})
                .exit_code,
            2);
  EXPECT_EQ(roar::testing::RunCommand({ROAR_ROBOT_BINARY, "exec", "--scene", Data("cut.scene.json"),
                                       "--action", "cut(a,b,c)", "--push", "knife:1,2@3"})
                .exit_code,
            2);
  auto unknown = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "exec", "--scene",
                                            Data("cut.scene.json"), "--action", "juggle(a,b)",
                                            "--trajectory", "/dev/null", "--events", "/dev/null"});
  EXPECT_EQ(unknown.exit_code, 3) << unknown.out << unknown.err;
  EXPECT_NE(unknown.out.find("no action 'juggle'"), std::string::npos) << unknown.out;
  auto no_scene = roar::testing::RunCommand(
      {ROAR_ROBOT_BINARY, "exec", "--scene", "/nonexistent.scene.json", "--action", "cut(a,b,c)"});
  EXPECT_EQ(no_scene.exit_code, 3) << no_scene.err;
}

}  // namespace
}  // namespace roar::robot
