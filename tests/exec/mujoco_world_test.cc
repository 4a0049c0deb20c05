// Tests of the simulated world's construction from scene files: bodies by category, cutting
// pairs, grasp welds, and errors naming the object.
#include "mujoco_world.h"

#include "roar_testing_core.h"

namespace roar::exec {
namespace {

Scene Parse(const std::string& text) {
  auto scene = ParseScene(text, "test.scene.json");
  EXPECT_TRUE(scene.ok()) << scene.status();
  return scene.ok() ? *scene : Scene();
}

constexpr const char* kKitchen = R"({"objects": [
  {"name": "hand", "category": "manipulator", "pose": {"position": [0, 0, 0.4]}},
  {"name": "table", "category": "table", "pose": {"position": [0.55, 0, 0]}},
  {"name": "cucumber", "category": "cucumber", "pose": {"position": [0.5, 0, 0.42]}},
  {"name": "knife", "category": "knife", "pose": {"position": [0.5, 0.2, 0.415]}},
  {"name": "banana", "category": "banana", "pose": {"position": [0.4, -0.2, 0.42]}}
]})";

TEST(MujocoWorld, BuildsOneBodyPerObjectByCategory) {
  auto files = LoadModelFiles("");
  ROAR_ASSERT_OK(files);
  auto world = BuildWorld(Parse(kKitchen), *files);
  ROAR_ASSERT_OK(world);
  ASSERT_EQ(world->objects.size(), 5u);
  EXPECT_TRUE(world->objects[0].manipulator);
  EXPECT_EQ(world->base.position[2], 0.4);
  EXPECT_TRUE(world->objects[1].fixed);
  EXPECT_TRUE(world->objects[2].cuttable);
  EXPECT_TRUE(world->objects[3].cuts);
  EXPECT_TRUE(world->objects[4].graspable);  // a banana is like a cucumber
  const std::string& xml = world->xml;
  EXPECT_NE(xml.find("<body name=\"o_cucumber\" pos=\"0.5 0 0.42\""), std::string::npos);
  EXPECT_EQ(xml.find("<body name=\"o_table\" pos=\"0.55 0 0\" quat=\"1 0 0 0\"><freejoint"),
            std::string::npos);
  EXPECT_NE(xml.find("<weld name=\"grasp_knife\" body1=\"hand\" body2=\"o_knife\""),
            std::string::npos);
  // The knife's blade passes through both cuttable objects; its handle does not.
  EXPECT_NE(xml.find("<exclude body1=\"o_knife\" body2=\"o_cucumber\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<pair geom1=\"o_knife_g1\" geom2=\"o_banana_g0\" condim=\"3\" "
                     "margin=\"0.002\" gap=\"10\"/>"),
            std::string::npos);
  EXPECT_NE(xml.find("<pair geom1=\"o_knife_g0\" geom2=\"o_banana_g0\" condim=\"3\" "
                     "margin=\"0.002\" gap=\"0.002\"/>"),
            std::string::npos);
}

// Fixed objects collide as fixed ones (type 4); a container's extra bottom squares and walls
// do not meet them (the bowl rests on its first square), everything else meets everything.
TEST(MujocoWorld, FiltersCollisionsWithFixedObjects) {
  auto files = LoadModelFiles("");
  ROAR_ASSERT_OK(files);
  auto world = BuildWorld(Parse(R"({"objects": [
    {"name": "hand", "category": "manipulator", "pose": {"position": [0, 0, 0.4]}},
    {"name": "table", "category": "table", "pose": {"position": [0.55, 0, 0]}},
    {"name": "bowl", "category": "bowl", "pose": {"position": [0.5, 0, 0.43]}}
  ]})"),
                          *files);
  ROAR_ASSERT_OK(world);
  const std::string& xml = world->xml;
  auto geom = [&](const std::string& name) {
    size_t at = xml.find("<geom name=\"" + name + "\"");
    return at == std::string::npos ? std::string() : xml.substr(at, xml.find("/>", at) - at);
  };
  EXPECT_NE(geom("o_table_g0").find(" contype=\"4\" conaffinity=\"0\""), std::string::npos)
      << geom("o_table_g0");
  EXPECT_EQ(geom("o_bowl_g0").find("conaffinity"), std::string::npos) << geom("o_bowl_g0");
  for (const char* g : {"o_bowl_g1", "o_bowl_g2", "o_bowl_g3"}) {
    EXPECT_NE(geom(g).find(" conaffinity=\"3\""), std::string::npos) << geom(g);
  }
  EXPECT_EQ(geom("o_bowl_g4").find("conaffinity"), std::string::npos) << geom("o_bowl_g4");
}

TEST(MujocoWorld, TheSourceModelsMatchTheBuiltInCopies) {
  auto built_in = LoadModelFiles("");
  auto from_dir = LoadModelFiles(ROAR_MODELS_SOURCE_DIR);
  ROAR_ASSERT_OK(built_in);
  ROAR_ASSERT_OK(from_dir);
  EXPECT_EQ(built_in->arm_xml, from_dir->arm_xml);
  EXPECT_EQ(built_in->objects_json, from_dir->objects_json);
  EXPECT_EQ(LoadModelFiles("/nonexistent").status().code(), absl::StatusCode::kNotFound);
}

TEST(MujocoWorld, ErrorsNameTheObjectAndItsLine) {
  auto files = LoadModelFiles("");
  ROAR_ASSERT_OK(files);
  auto unknown = BuildWorld(Parse(R"({"objects": [
    {"name": "hand", "category": "manipulator", "pose": {"position": [0, 0, 0.4]}},
    {"name": "duck", "category": "rubber_duck", "pose": {"position": [0.5, 0, 0.42]}}]})"),
                            *files);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(
      unknown.status().message().find("object 'duck' (line 3): no simulated body for "
                                      "category 'rubber_duck' (known: manipulator, banana, board"),
      std::string::npos)
      << unknown.status();
  auto no_arm = BuildWorld(
      Parse(
          R"({"objects": [{"name": "cup", "category": "cup", "pose": {"position": [0, 0, 1]}}]})"),
      *files);
  ASSERT_FALSE(no_arm.ok());
  EXPECT_NE(no_arm.status().message().find("exactly one object of category 'manipulator'"),
            std::string::npos);
  auto bad_name = BuildWorld(Parse(R"({"objects": [
    {"name": "hand", "category": "manipulator", "pose": {"position": [0, 0, 0.4]}},
    {"name": "cup\"x", "category": "cup", "pose": {"position": [0.5, 0, 0.42]}}]})"),
                             *files);
  EXPECT_EQ(bad_name.status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace roar::exec
