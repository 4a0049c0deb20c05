// Scene files (*.scene.json): the objects present in the robot's scene, each
// with a name, a category and a pose. Substitution reads the names; the
// simulator builds its world from the same file.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace roar::exec {

// Position (metres, world frame) and orientation (unit quaternion w, x, y, z).
struct Pose {
  std::array<double, 3> position{0, 0, 0};
  std::array<double, 4> orientation{1, 0, 0, 0};
};

// One object of a scene.
struct SceneObject {
  // Unique name, as the planning problem and ROAR know it ("cucumber", "hand").
  std::string name;
  // What kind of thing it is ("cucumber", "knife", "manipulator", "table");
  // the simulator chooses the object's body by category.
  std::string category;
  // Where it is.
  Pose pose;
  // Optional numeric attributes for the simulator (e.g. "length": 0.2).
  std::map<std::string, double> attributes;
  // Line of the object in its file (1-based; 0 when not from a file).
  int line = 0;
};

// The objects present in a scene, in file order.
struct Scene {
  // Optional scene name.
  std::string name;
  std::vector<SceneObject> objects;

  // The object with this name, or nullptr.
  const SceneObject* Find(std::string_view name) const;
  // Every object name, in file order.
  std::vector<std::string> Names() const;
};

// Parses a scene from JSON text. `source` names the text in errors
// ("salad.scene.json"). Syntax errors and invalid content are
// INVALID_ARGUMENT "SOURCE:LINE:COLUMN: what was expected".
absl::StatusOr<Scene> ParseScene(std::string_view text, const std::string& source);

// Reads and parses a scene file; NOT_FOUND if it cannot be read.
absl::StatusOr<Scene> LoadScene(const std::filesystem::path& path);

// Writes a scene as JSON (the same format ParseScene reads).
std::string SceneToJson(const Scene& scene);

}  // namespace roar::exec
