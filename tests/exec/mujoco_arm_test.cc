// Tests of the MuJoCo arm backend on the real simulation: the world from a scene file, the IK
// reaching commanded poses, grasping by contact plus weld, touching relations from contacts,
// disturbances.
#include <cmath>

#include "roar/exec/arm.h"
#include "roar_testing_core.h"

namespace roar::exec {
namespace {

std::unique_ptr<ArmBackend> MakeArm(const std::string& scene_file, ArmOptions options = {}) {
  auto scene = LoadScene(std::string(ROAR_EXEC_TEST_DATA) + "/" + scene_file);
  EXPECT_TRUE(scene.ok()) << scene.status();
  auto arm = CreateArm("mujoco", *scene, options);
  EXPECT_TRUE(arm.ok()) << arm.status();
  return arm.ok() ? *std::move(arm) : nullptr;
}

// A straight path from the hand's position to `to`, pointing down with heading `yaw`.
std::vector<Pose> Line(const ArmBackend& arm, Vec3 to, double seconds, double yaw = 0) {
  Pose from = arm.HandPose();
  int n = static_cast<int>(seconds / arm.control_period());
  std::vector<Pose> path;
  for (int i = 1; i <= n; ++i) {
    double s = static_cast<double>(i) / n;
    s = s * s * (3 - 2 * s);
    Pose p;
    for (int k = 0; k < 3; ++k) p.position[k] = from.position[k] + s * (to[k] - from.position[k]);
    p.orientation = {0, std::cos(yaw / 2), std::sin(yaw / 2), 0};
    path.push_back(p);
  }
  return path;
}

double Distance(const Vec3& a, const Vec3& b) {
  return std::sqrt(std::pow(a[0] - b[0], 2) + std::pow(a[1] - b[1], 2) + std::pow(a[2] - b[2], 2));
}

TEST(MujocoArm, BuildsTheWorldOfTheSceneAndLetsItSettle) {
  auto arm = MakeArm("pick_place.scene.json");
  ASSERT_NE(arm, nullptr);
  EXPECT_EQ(arm->manipulator(), "hand");
  EXPECT_EQ(arm->objects(), (std::vector<std::string>{"hand", "table", "board", "cucumber"}));
  EXPECT_NEAR(arm->time(), 0.3, 1e-6);
  auto cucumber = arm->Object("cucumber");
  ROAR_ASSERT_OK(cucumber);
  EXPECT_LT(Distance(cucumber->pose.position, {0.45, -0.2, 0.42}), 0.003);
  EXPECT_NEAR(cucumber->yaw, M_PI / 2, 0.01);
  EXPECT_NEAR(cucumber->min[2], 0.40, 0.003);
  EXPECT_TRUE(cucumber->graspable);
  EXPECT_TRUE(arm->Touching("cucumber", "table"));
  EXPECT_TRUE(arm->Touching("board", "table"));
  EXPECT_FALSE(arm->Touching("cucumber", "board"));
  EXPECT_FALSE(arm->Touching("hand", "cucumber"));
  EXPECT_EQ(arm->Object("spoon").status().code(), absl::StatusCode::kNotFound);
  // The hand starts 45 cm in front of the base and 25 cm above it, pointing down.
  EXPECT_LT(Distance(arm->HandPose().position, {0.45, 0, 0.65}), 0.002);
  EXPECT_NEAR(arm->GripperOpening(), 0.09, 0.002);
}

// Containers rest on the table on their first bottom square (their walls and other squares do
// not meet fixed objects): they stand still, and the dressing stays in the bottle.
TEST(MujocoArm, ContainersRestOnTheTableOnTheirFirstSquare) {
  auto scene = ParseScene(R"({"objects": [
    {"name": "hand", "category": "manipulator", "pose": {"position": [0, 0, 0.4]}},
    {"name": "table", "category": "table", "pose": {"position": [0.55, 0, 0]}},
    {"name": "bowl", "category": "bowl", "pose": {"position": [0.56, -0.14, 0.43]}},
    {"name": "bottle", "category": "bottle",
     "pose": {"position": [0.46, -0.32, 0.46], "orientation": [0.7071, 0, 0, 0.7071]}},
    {"name": "dressing", "category": "dressing", "pose": {"position": [0.46, -0.32, 0.416]}},
    {"name": "board", "category": "board",
     "pose": {"position": [0.5, 0.2, 0.41], "orientation": [0.7071, 0, 0, -0.7071]}}
  ]})",
                          "rest.scene.json");
  ROAR_ASSERT_OK(scene);
  auto arm = CreateArm("mujoco", *scene);
  ROAR_ASSERT_OK(arm);
  ROAR_ASSERT_OK((*arm)->Wait(1.0, nullptr, {}));
  for (auto [name, z] : {std::pair{"bowl", 0.43}, {"bottle", 0.46}, {"board", 0.41}}) {
    auto o = (*arm)->Object(name);
    ROAR_ASSERT_OK(o);
    EXPECT_NEAR(o->pose.position[2], z, 0.001) << name;
    EXPECT_NEAR(o->min[2], 0.40, 0.001) << name;
    EXPECT_TRUE((*arm)->Touching(name, "table")) << name;
  }
  auto bottle = (*arm)->Object("bottle");
  auto dressing = (*arm)->Object("dressing");
  ROAR_ASSERT_OK(bottle);
  ROAR_ASSERT_OK(dressing);
  for (const Vec3& drop : dressing->parts) {
    EXPECT_GT(drop[2], 0.40) << "a drop fell through the bottle's bottom";
    EXPECT_LT(std::hypot(drop[0] - bottle->pose.position[0], drop[1] - bottle->pose.position[1]),
              0.03);
  }
}

TEST(MujocoArm, FollowsPosesGraspsLiftsAndReleases) {
  auto arm = MakeArm("pick_place.scene.json");
  ASSERT_NE(arm, nullptr);
  auto cucumber = arm->Object("cucumber");
  ROAR_ASSERT_OK(cucumber);
  Vec3 g = cucumber->grasp;
  ROAR_ASSERT_OK(arm->Follow(Line(*arm, {g[0], g[1], g[2] + 0.08}, 1.2, M_PI / 2), nullptr, {}));
  ROAR_ASSERT_OK(arm->Follow(Line(*arm, g, 0.8, M_PI / 2), nullptr, {}));
  ROAR_ASSERT_OK(arm->Wait(0.2, nullptr, {}));
  // The IK brings the tool centre point to the commanded pose.
  EXPECT_LT(Distance(arm->HandPose().position, g), 0.002);
  EXPECT_FALSE(arm->Touching("hand", "cucumber"));

  ROAR_ASSERT_OK(arm->Grasp("cucumber", nullptr, {}));
  EXPECT_EQ(arm->Held(), "cucumber");
  EXPECT_TRUE(arm->Touching("hand", "cucumber"));
  EXPECT_NEAR(arm->GripperOpening(), 0.04, 0.002);  // the cucumber's diameter

  ROAR_ASSERT_OK(arm->Follow(Line(*arm, {g[0], g[1], g[2] + 0.1}, 0.8, M_PI / 2), nullptr, {}));
  ROAR_ASSERT_OK(arm->Wait(0.2, nullptr, {}));
  auto lifted = arm->Object("cucumber");
  ROAR_ASSERT_OK(lifted);
  EXPECT_NEAR(lifted->pose.position[2], cucumber->pose.position[2] + 0.1, 0.005);
  EXPECT_FALSE(arm->Touching("cucumber", "table"));
  EXPECT_TRUE(arm->Touching("hand", "cucumber"));

  ROAR_ASSERT_OK(arm->Release(nullptr, {}));
  EXPECT_EQ(arm->Held(), std::nullopt);
  ROAR_ASSERT_OK(arm->Wait(0.5, nullptr, {}));
  EXPECT_TRUE(arm->Touching("cucumber", "table"));  // it fell back
  EXPECT_FALSE(arm->Touching("hand", "cucumber"));
  auto t = arm->timings();
  EXPECT_GT(t.control_steps, 300);
}

TEST(MujocoArm, GraspingNothingClosesTheFingers) {
  auto arm = MakeArm("pick_place.scene.json");
  ASSERT_NE(arm, nullptr);
  ROAR_ASSERT_OK(arm->Grasp("cucumber", nullptr, {}));
  EXPECT_EQ(arm->Held(), std::nullopt);
  EXPECT_LT(arm->GripperOpening(), 0.003);
}

TEST(MujocoArm, MonitorsAndStopTokensEndMotions) {
  auto arm = MakeArm("pick_place.scene.json");
  ASSERT_NE(arm, nullptr);
  int steps = 0;
  auto path = Line(*arm, {0.45, 0, 0.55}, 1.0);
  ROAR_ASSERT_OK(arm->Follow(path, [&] { return ++steps < 10; }, {}));
  EXPECT_EQ(steps, 10);
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(arm->Follow(path, nullptr, stop.get_token()).code(), absl::StatusCode::kCancelled);
}

TEST(MujocoArm, ADisturbancePushesAnObjectAway) {
  ArmOptions options;
  options.disturbances.push_back({"cucumber", {0, -6, 0}, 0.4, 0.15});
  auto arm = MakeArm("pick_place.scene.json", options);
  ASSERT_NE(arm, nullptr);
  ROAR_ASSERT_OK(arm->Wait(1.0, nullptr, {}));
  auto cucumber = arm->Object("cucumber");
  ROAR_ASSERT_OK(cucumber);
  EXPECT_LT(cucumber->pose.position[1], -0.25);
}

// The reach check: a pose above the table in front of the arm is reachable, one 2 m away is out
// of reach, one below the table top makes the arm hit the table; checking moves nothing.
TEST(MujocoArm, ChecksReachWithoutMovingAnything) {
  auto arm = MakeArm("pick_place.scene.json");
  ASSERT_NE(arm, nullptr);
  Pose hand = arm->HandPose();
  auto cucumber = arm->Object("cucumber");
  ROAR_ASSERT_OK(cucumber);
  double t = arm->time();
  Pose pose;
  pose.orientation = {0, 1, 0, 0};  // pointing down
  pose.position = {0.45, -0.2, 0.52};
  auto above = arm->CheckReach(pose);
  ROAR_ASSERT_OK(above);
  EXPECT_TRUE(above->reachable) << above->reason;
  EXPECT_EQ(above->reason, "");
  EXPECT_LT(above->residual, 0.01);
  pose.position = {2.0, 0, 0.6};
  auto far = arm->CheckReach(pose);
  ROAR_ASSERT_OK(far);
  EXPECT_FALSE(far->reachable);
  EXPECT_NE(far->reason.find("out of reach"), std::string::npos) << far->reason;
  EXPECT_GT(far->residual, 0.5);
  pose.position = {0.45, 0.2, 0.35};
  auto below = arm->CheckReach(pose);
  ROAR_ASSERT_OK(below);
  EXPECT_FALSE(below->reachable);
  EXPECT_NE(below->reason.find("the arm hits the table"), std::string::npos) << below->reason;
  EXPECT_EQ(arm->time(), t);
  EXPECT_LT(Distance(arm->HandPose().position, hand.position), 1e-9);
  auto after = arm->Object("cucumber");
  ROAR_ASSERT_OK(after);
  EXPECT_LT(Distance(after->pose.position, cucumber->pose.position), 1e-9);
}

TEST(MujocoArm, UnknownBackendsAreNamed) {
  Scene scene;
  auto arm = CreateArm("kuka-fri", scene);
  EXPECT_EQ(arm.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(arm.status().message().find("known: mujoco"), std::string::npos) << arm.status();
  EXPECT_EQ(ArmBackendNames(), (std::vector<std::string>{"mujoco"}));
}

}  // namespace
}  // namespace roar::exec
