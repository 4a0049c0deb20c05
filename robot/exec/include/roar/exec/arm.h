// The arm backend interface (a simulated or a real arm with a gripper) and the registry of its
// implementations, which register themselves by name in their own .cc.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/exec/dmp.h"
#include "roar/exec/scene.h"

namespace roar::exec {

// What a backend knows about one object of its world, in the world frame.
struct ObjectInfo {
  // Scene name and category.
  std::string name;
  std::string category;
  // Pose of the object's body.
  Pose pose;
  // Axis-aligned bounds of its geometry.
  Vec3 min{}, max{};
  // Where the tool centre point goes to grasp it, and its functional point (a knife's edge, a
  // spoon's tip; the bottom centre for other objects).
  Vec3 grasp{}, tool{};
  // Heading of the object's long axis about the vertical (radians).
  double yaw = 0;
  // The direction from its grasp towards its functional end (a knife's tip, a spoon's head).
  Vec3 tool_axis{0, 0, -1};
  // Whether the gripper can hold it, and whether it holds things (a bowl, a bottle).
  bool graspable = false;
  bool container = false;
  // Whether it never moves (a table), and whether a blade parts it (a cucumber).
  bool fixed = false;
  bool cuttable = false;
  // Positions of its parts: the segments of a cuttable vegetable, the drops of a dressing;
  // the body's position for other objects.
  std::vector<Vec3> parts;
  // How many pieces it is in: 1 for a whole object, more once cut (a dressing: its drops).
  int pieces = 1;
};

// An RGB image, 3 bytes per pixel, rows from the top.
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};

// Where a snapshot is taken from: a camera orbiting `lookat` (world frame) at `distance`
// metres, `azimuth` degrees about the vertical (0: looking along +x) and `elevation` degrees
// (negative: from above). A size of 0 takes the backend's default. A draft view leaves out
// shadows, reflections and antialiasing: with software rendering several times faster (videos).
struct CameraView {
  Vec3 lookat{0.55, -0.05, 0.45};
  double distance = 1.25;
  double azimuth = 205;
  double elevation = -38;
  int width = 0, height = 0;
  bool draft = false;
};

// A force pushed on an object's centre of mass during [start, start + duration) seconds of
// simulated time: how tests and `roar-robot exec --push` disturb an execution.
struct Disturbance {
  std::string object;
  Vec3 force{};
  double start = 0;
  double duration = 0;
};

// Options common to backends; a backend ignores what it cannot do.
struct ArmOptions {
  // Directory of the backend's model files; empty: the files built into the program.
  std::string model_dir;
  // Simulated seconds the world settles before anything moves.
  double settle_time = 0.3;
  // Pushes applied during the simulation (fault injection).
  std::vector<Disturbance> disturbances;
};

// Wall-clock seconds a backend spent, for benchmarks (zero where not measured).
struct ArmTimings {
  long control_steps = 0;
  double physics = 0;   // stepping the simulation
  double ik = 0;        // inverse kinematics
  double contacts = 0;  // reading touching relations
};

// Whether the arm can bring its tool centre point to a pose: inverse kinematics within the joint
// limits, and no part of the arm inside a fixed object (the table) once there.
struct ReachCheck {
  bool reachable = false;
  // Why not: "out of reach: the inverse kinematics ends 0.41 m from it", "the gripper cannot
  // point down there (0.30 rad off)" (either may add "; joints at their limits: a6"), "the arm
  // hits the table (4.2 mm deep)"; "" when reachable.
  std::string reason;
  // Distance left between the pose and the tool centre point of the best configuration (m).
  double residual = 0;
};

// Called after every control step of a motion; returning false stops the motion there.
using StepMonitor = std::function<bool()>;

// An arm with a two-finger gripper in a world of named objects. Motions run one control step
// at a time and call a monitor after each; they end early when the monitor says so or the stop
// token is triggered (then CANCELLED).
class ArmBackend {
 public:
  virtual ~ArmBackend() = default;

  // Seconds since the world was built, and the length of one control step.
  virtual double time() const = 0;
  virtual double control_period() const = 0;
  // The name of the manipulator object (the hand) and of every object, the hand included.
  virtual const std::string& manipulator() const = 0;
  virtual const std::vector<std::string>& objects() const = 0;
  // The object named `name`; NOT_FOUND otherwise.
  virtual absl::StatusOr<ObjectInfo> Object(std::string_view name) const = 0;
  // Pose of the tool centre point (between the fingertips).
  virtual Pose HandPose() const = 0;
  // Distance between the fingers (metres).
  virtual double GripperOpening() const = 0;
  // The object held by the gripper, if any.
  virtual std::optional<std::string> Held() const = 0;
  // Whether objects `a` and `b` touched at the end of the last control step.
  virtual bool Touching(std::string_view a, std::string_view b) const = 0;

  // Moves the tool centre point through `path`, one pose per control step; the last pose is
  // held once reached.
  virtual absl::Status Follow(std::span<const Pose> path, const StepMonitor& monitor,
                              std::stop_token stop) = 0;
  // Closes the fingers until both touch `object`, then holds it (in simulation: a weld);
  // returns OK when the fingers have closed, whether or not they caught the object.
  virtual absl::Status Grasp(std::string_view object, const StepMonitor& monitor,
                             std::stop_token stop) = 0;
  // Lets go of the held object and opens the fingers.
  virtual absl::Status Release(const StepMonitor& monitor, std::stop_token stop) = 0;
  // Closes the fingers fully without holding anything (to push or poke with them).
  virtual absl::Status Close(const StepMonitor& monitor, std::stop_token stop) = 0;
  // Waits `seconds` holding the current command.
  virtual absl::Status Wait(double seconds, const StepMonitor& monitor, std::stop_token stop) = 0;

  // Time spent so far (benchmarks).
  virtual ArmTimings timings() const = 0;

  // Whether the tool centre point can reach `target` from the arm's current configuration,
  // without moving anything; UNIMPLEMENTED for a backend that cannot tell.
  virtual absl::StatusOr<ReachCheck> CheckReach(const Pose& target) const;

  // An image of the world now; UNIMPLEMENTED for a backend without a camera.
  virtual absl::StatusOr<Image> Snapshot(const CameraView& view);
};

// Builds a backend for the world of `scene`.
using ArmFactory = std::function<absl::StatusOr<std::unique_ptr<ArmBackend>>(
    const Scene& scene, const ArmOptions& options)>;

// Registers a backend by name at static-initialisation time:
//   const ArmRegistrar kMujoco("mujoco", &CreateMujocoArm);
class ArmRegistrar {
 public:
  ArmRegistrar(std::string name, ArmFactory factory);
};

// A new backend of the registered kind `name` ("mujoco"); NOT_FOUND names the known kinds.
absl::StatusOr<std::unique_ptr<ArmBackend>> CreateArm(std::string_view name, const Scene& scene,
                                                      const ArmOptions& options = {});
// Names of the registered backends, sorted.
std::vector<std::string> ArmBackendNames();

}  // namespace roar::exec
