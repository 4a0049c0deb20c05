// Tests of scene files: parsing, validation errors with line numbers, the CLI.
#include "roar/exec/scene.h"

#include <fstream>

#include "roar_testing_core.h"

namespace roar::exec {
namespace {

constexpr const char* kKitchen = R"({
  "name": "kitchen",
  "objects": [
    {"name": "hand", "category": "manipulator",
     "pose": {"position": [0.0, 0.0, 0.5]}},
    {"name": "table", "category": "table",
     "pose": {"position": [0.5, 0.0, 0.0], "orientation": [2, 0, 0, 0]}},
    {"name": "banana", "category": "banana",
     "pose": {"position": [0.45, -0.1, 0.42], "orientation": [0.7071, 0, 0, 0.7071]},
     "attributes": {"length": 0.18}}
  ]
})";

TEST(Scene, ParsesNamesCategoriesPosesAndAttributes) {
  auto scene = ParseScene(kKitchen, "kitchen.scene.json");
  ROAR_ASSERT_OK(scene);
  EXPECT_EQ(scene->name, "kitchen");
  EXPECT_EQ(scene->Names(), (std::vector<std::string>{"hand", "table", "banana"}));
  const SceneObject* banana = scene->Find("banana");
  ASSERT_NE(banana, nullptr);
  EXPECT_EQ(banana->category, "banana");
  EXPECT_DOUBLE_EQ(banana->pose.position[2], 0.42);
  EXPECT_DOUBLE_EQ(banana->attributes.at("length"), 0.18);
  EXPECT_EQ(banana->line, 8);
  // Orientation defaults to identity and is normalised.
  EXPECT_EQ(scene->Find("hand")->pose.orientation, (std::array<double, 4>{1, 0, 0, 0}));
  EXPECT_EQ(scene->Find("table")->pose.orientation, (std::array<double, 4>{1, 0, 0, 0}));
  EXPECT_EQ(scene->Find("spoon"), nullptr);
}

TEST(Scene, RoundTripsThroughJson) {
  auto scene = ParseScene(kKitchen, "kitchen.scene.json");
  ROAR_ASSERT_OK(scene);
  auto again = ParseScene(SceneToJson(*scene), "written");
  ROAR_ASSERT_OK(again);
  EXPECT_EQ(again->Names(), scene->Names());
  EXPECT_EQ(again->Find("banana")->pose.position, scene->Find("banana")->pose.position);
}

void ExpectError(const std::string& text, const std::string& where, const std::string& what) {
  auto scene = ParseScene(text, "bad.scene.json");
  ASSERT_FALSE(scene.ok()) << text;
  EXPECT_EQ(scene.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(scene.status().message().find(where), std::string::npos) << scene.status();
  EXPECT_NE(scene.status().message().find(what), std::string::npos) << scene.status();
}

TEST(Scene, SyntaxErrorsNameLineAndColumn) {
  ExpectError("{\n  \"objects\": [\n    {\"name\": \"cup\",,}\n  ]\n}",
              "bad.scene.json:3:", "invalid JSON");
  ExpectError("{\"objects\": [", "bad.scene.json:1:", "invalid JSON");
  ExpectError("", "bad.scene.json:1:1", "invalid JSON");
  // A number too large for a double is an error, not an exception (found by fuzzing).
  ExpectError("{\"objects\": [{\"name\": \"cup\", \"pose\": {\"position\": [1e999999, 0, 0]}}]}",
              "bad.scene.json", "invalid JSON: number overflow");
}

TEST(Scene, InvalidContentNamesTheLineAndTheField) {
  ExpectError(
      "{\n \"objects\": [\n  {\"name\": \"cup\", \"category\": \"cup\",\n   \"pose\": "
      "{\"position\": [1, 2]}}\n ]\n}",
      "bad.scene.json:4:", "objects[0].pose.position: expected an array of 3 numbers");
  ExpectError("{\"objects\": [{\"name\": \"cup\", \"pose\": {\"position\": [1,2,3]}}]}",
              "bad.scene.json:1:", "missing \"category\"");
  ExpectError(
      "{\"objects\": [\n{\"name\": \"cup\", \"category\": \"cup\", \"pose\": {\"position\": "
      "[0,0,0]}},\n"
      "{\"name\": \"cup\", \"category\": \"mug\", \"pose\": {\"position\": [0,0,0]}}]}",
      "bad.scene.json:3:", "duplicate object name 'cup'");
  ExpectError(
      "{\"objects\": [{\"name\": \"a b\", \"category\": \"x\", \"pose\": {\"position\": "
      "[0,0,0]}}]}",
      "objects[0].name", "not a valid name");
  ExpectError(
      "{\"objects\": [{\"name\": \"cup\", \"category\": \"cup\", \"pose\": {\"position\": [0,0,0], "
      "\"orientation\": [0,0,0,0]}}]}",
      "objects[0].pose.orientation", "must not be zero");
  ExpectError(
      "{\"objects\": [{\"name\": \"cup\", \"category\": \"cup\", \"colour\": \"red\", "
      "\"pose\": {\"position\": [0,0,0]}}]}",
      "objects[0].colour", "unknown field");
  ExpectError("[1, 2]", "bad.scene.json:1:", "a scene is a JSON object");
}

TEST(Scene, MissingFileIsNotFound) {
  auto scene = LoadScene("/nonexistent/kitchen.scene.json");
  EXPECT_EQ(scene.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(scene.status().message().find("/nonexistent/kitchen.scene.json"), std::string::npos);
}

TEST(SceneCommand, ListsObjectsAndReportsErrors) {
  roar::testing::TempDir dir;
  std::string good = (dir.path() / "kitchen.scene.json").string();
  std::ofstream(good) << kKitchen;
  auto r = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "scene", good});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("kitchen: 3 objects"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("banana"), std::string::npos);
  std::string bad = (dir.path() / "bad.scene.json").string();
  std::ofstream(bad) << "{\n\"objects\": [}\n";
  r = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "scene", bad});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bad.scene.json:2:"), std::string::npos) << r.err;
  r = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("scene"), std::string::npos);
  r = roar::testing::RunCommand({ROAR_ROBOT_BINARY, "fly"});
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
}  // namespace roar::exec
