// Builds the MJCF text of a simulated world from a scene: the arm model plus one body per scene
// object, chosen by category from the object catalogue (robot/models/objects.json).
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/exec/dmp.h"
#include "roar/exec/scene.h"

namespace roar::exec {

// The texts of the model files: the arm (MJCF with insertion markers) and the catalogue.
struct ModelFiles {
  std::string arm_xml;
  std::string objects_json;
};

// Reads arm7.xml and objects.json from `dir`, or the copies built into the program when `dir`
// is empty.
absl::StatusOr<ModelFiles> LoadModelFiles(const std::string& dir);

// One scene object as simulated.
struct WorldObject {
  std::string name;
  std::string category;
  // Names of its MuJoCo bodies, the root first (none for the manipulator, which is the arm).
  // A segmented object (a cucumber) has one body per segment, a particle object (the dressing)
  // one per particle; the others have one.
  std::vector<std::string> bodies;
  // Welds holding consecutive segments together (cutting deactivates them), in segment order.
  std::vector<std::string> segment_welds;
  // Geoms of a cutter's blades (they pass through cuttable objects).
  std::vector<std::string> blade_geoms;
  bool manipulator = false;
  bool fixed = false;
  bool graspable = false;
  bool cuts = false;
  // A cutter whose blade parts nothing (scene attribute "blunt").
  bool blunt = false;
  bool cuttable = false;
  bool container = false;
  // The root body's name ("" for the manipulator).
  const std::string& body() const;
  // Grasp and tool points and the long axis's heading, in the root body's frame.
  Vec3 grasp{}, tool{};
  double axis_yaw = 0;
  // The direction from the grasp towards the functional end, in the root body's frame.
  Vec3 tool_axis{0, 0, -1};
};

// A world ready to load: MJCF text, the objects in scene order, the pose of the arm's base.
struct World {
  std::string xml;
  std::vector<WorldObject> objects;
  Pose base;
};

// Builds the world of `scene`. Exactly one object must have category "manipulator" (its pose is
// the arm's base); every other category must be in the catalogue. Errors name the object and
// its scene-file line.
absl::StatusOr<World> BuildWorld(const Scene& scene, const ModelFiles& files);

}  // namespace roar::exec
