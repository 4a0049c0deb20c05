// The MuJoCo arm backend ("mujoco"): a simulated 7-DoF arm with a two-finger gripper, inverse
// kinematics by damped least squares, grasping by finger contact plus a weld, touching relations
// from MuJoCo's contacts, cutting (segment welds that a blade going through to the support
// breaks), offscreen snapshots.
//
// Timing: physics steps every 2 ms (arm7.xml); the controller runs every 5 steps (100 Hz): it
// solves the IK for the commanded pose, sets the joint servos, steps, then reads the contacts.
// IK: 3 damped-least-squares iterations per control step, warm-started from the last command,
// dq = J^T (J J^T + lambda^2 I)^-1 e with lambda = 0.03 (bounded steps near the stretched-arm
// singularity, sub-millimetre residual elsewhere), plus a null-space pull (gain 0.05) towards
// the home posture so the redundant elbow does not drift.
#include <mujoco/mujoco.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "mujoco_render.h"
#include "mujoco_world.h"
#include "roar/common/status.h"
#include "roar/exec/arm.h"

namespace roar::exec {
namespace {

constexpr int kArmJoints = 7;
constexpr int kSubsteps = 5;
constexpr int kIkIterations = 3;
constexpr double kIkDamping = 0.03;
constexpr double kNullGain = 0.05;
constexpr double kTouchDistance = 0.0015;  // a contact closer than this is touching (m)
constexpr double kFingerSpeed = 0.15;      // m/s per finger while opening or closing
constexpr double kFingerOpen = 0.045;      // per finger: 9 cm between the fingers
constexpr double kSqueeze = 0.004;         // finger target inside the object once caught (m)
constexpr std::array<const char*, kArmJoints> kJointNames = {"a1", "a2", "a3", "a4",
                                                             "a5", "a6", "a7"};

using Clock = std::chrono::steady_clock;
using Vec7 = Eigen::Matrix<double, kArmJoints, 1>;

// MuJoCo 2.2.2's box-box test sometimes adds a contact centimetres to a metre deep among the
// right ones (boxes resting at exactly zero distance; squares turned by 22.5 degrees stacked on
// each other), which throws the boxes away. No contact in these worlds is deeper than a few
// millimetres, so the wrapper drops the ones deeper than this.
constexpr double kBogusDepth = 0.01;
mjfCollision box_box = nullptr;

int BoxBoxWithoutBogusContacts(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2,
                               mjtNum margin) {
  int n = box_box(m, d, con, g1, g2, margin);
  int kept = 0;
  for (int i = 0; i < n; ++i) {
    if (con[i].dist > -kBogusDepth) con[kept++] = con[i];
  }
  return kept;
}

// Compiles an MJCF text (through a virtual file system); nullptr with `error` filled on failure.
mjModel* LoadModel(const std::string& xml, char* error, int error_size) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  constexpr char kName[] = "world.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(xml.size())) != 0) {
    std::snprintf(error, error_size, "cannot allocate the MuJoCo virtual file");
    return nullptr;
  }
  int f = mj_findFileVFS(vfs.get(), kName);
  std::memcpy(vfs->filedata[f], xml.data(), xml.size());
  mjModel* m = nullptr;
  {
    // MuJoCo 2.2's XML parser and compiler are not thread-safe: arms built on several threads
    // (the benchmark runs the experiments side by side) load one at a time.
    static std::mutex load_mutex;
    std::lock_guard<std::mutex> lock(load_mutex);
    m = mj_loadXML(kName, vfs.get(), error, error_size);
  }
  mj_deleteVFS(vfs.get());
  return m;
}

void InstallBoxBoxFilter() {
  static std::once_flag once;
  std::call_once(once, [] {
    box_box = mjCOLLISIONFUNC[mjGEOM_BOX][mjGEOM_BOX];
    mjCOLLISIONFUNC[mjGEOM_BOX][mjGEOM_BOX] = &BoxBoxWithoutBogusContacts;
  });
}

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

Eigen::Quaterniond ToEigen(const std::array<double, 4>& q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
}

class MujocoArm final : public ArmBackend {
 public:
  static absl::StatusOr<std::unique_ptr<ArmBackend>> Create(const Scene& scene,
                                                            const ArmOptions& options);
  ~MujocoArm() override {
    if (ik_arm_ != nullptr) mj_deleteData(ik_arm_);
    if (reach_d_ != nullptr) mj_deleteData(reach_d_);
    if (reach_m_ != nullptr) mj_deleteModel(reach_m_);
    if (ik_ != nullptr) mj_deleteData(ik_);
    if (d_ != nullptr) mj_deleteData(d_);
    if (m_ != nullptr) mj_deleteModel(m_);
  }

  double time() const override { return d_->time; }
  double control_period() const override { return kSubsteps * m_->opt.timestep; }
  const std::string& manipulator() const override { return manipulator_; }
  const std::vector<std::string>& objects() const override { return names_; }
  absl::StatusOr<ObjectInfo> Object(std::string_view name) const override;
  Pose HandPose() const override;
  double GripperOpening() const override {
    return d_->qpos[finger_qadr_[0]] + d_->qpos[finger_qadr_[1]];
  }
  std::optional<std::string> Held() const override {
    if (held_ < 0) return std::nullopt;
    return names_[held_];
  }
  bool Touching(std::string_view a, std::string_view b) const override;

  absl::Status Follow(std::span<const Pose> path, const StepMonitor& monitor,
                      std::stop_token stop) override;
  absl::Status Grasp(std::string_view object, const StepMonitor& monitor,
                     std::stop_token stop) override;
  absl::Status Release(const StepMonitor& monitor, std::stop_token stop) override;
  absl::Status Close(const StepMonitor& monitor, std::stop_token stop) override;
  absl::Status Wait(double seconds, const StepMonitor& monitor, std::stop_token stop) override;
  ArmTimings timings() const override { return timings_; }
  absl::StatusOr<Image> Snapshot(const CameraView& view) override;

 private:
  MujocoArm() = default;
  absl::Status Init(const Scene& scene, const ArmOptions& options);
  // One control period with the current command; false when the monitor asks to stop.
  absl::StatusOr<bool> ControlStep(const StepMonitor& monitor, std::stop_token stop);
  void SolveIk(const Pose& target, int iterations);
  // Damped-least-squares iterations from `q` towards `target` with model `m` on its scratch
  // data `d` (the world and ik_, or the arm alone and reach_d_ or ik_arm_); the remaining
  // position (m) and orientation (rad) errors of the result.
  std::pair<double, double> IkIterations(const mjModel* m, mjData* d, const Pose& target,
                                         int iterations, Vec7* q, bool measure = true) const;
  absl::StatusOr<ReachCheck> CheckReach(const Pose& target) const override;
  void ReadContacts();
  // Breaks the segment welds a blade has gone through (see Blade).
  void Cut();
  int IndexOf(std::string_view name) const {
    auto it = index_.find(std::string(name));
    return it == index_.end() ? -1 : it->second;
  }

  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  mjData* ik_ = nullptr;  // scratch data for the IK's forward kinematics
  // The arm alone (arm7.xml without the scene's objects, its base where the world has it) and
  // its data, for the reach checks' inverse kinematics: the arm's bodies, joints and the TCP come
  // first in the world too, with the same ids, and their kinematics do not depend on the
  // objects, so each iteration computes the same chain without the world's other bodies, geoms
  // and degrees of freedom.
  mjModel* reach_m_ = nullptr;
  mjData* reach_d_ = nullptr;
  // The arm alone's data for the control steps' IK (SolveIk): a forward pass of 11 bodies
  // instead of the world's.
  mjData* ik_arm_ = nullptr;
  World world_;
  ArmOptions options_;
  std::string manipulator_;
  std::vector<std::string> names_;
  std::map<std::string, int> index_;
  std::vector<int> object_body_;  // object index -> root body id (-1: the arm)
  std::vector<int> body_object_;  // body id -> object index (-1: none, e.g. the floor)
  std::vector<int> weld_;         // object index -> weld equality id (-1: not graspable)
  std::vector<std::vector<int>> object_bodies_;  // object index -> its body ids, root first
  std::vector<std::vector<int>> segment_welds_;  // object index -> welds between its segments
  std::vector<char> cuttable_;                   // object index -> whether blades cut it
  // Fault injection: object index -> seconds after which a grasp of it slips (0: never), and
  // whether it slipped already (a grasp slips once).
  std::vector<double> slip_after_;
  std::vector<char> slipped_;
  double grasped_at_ = 0;
  // A cutter's blade geom. A weld between two segments breaks when the blade touches one of
  // them near their joint while the cutter touches something firm (the board below).
  struct Blade {
    int object = -1, geom = -1;
  };
  std::vector<Blade> blades_;
  std::vector<char> is_blade_;     // geom id -> a blade
  std::vector<char> blade_touch_;  // body id -> a blade touched it at the last control step
  std::unique_ptr<OffscreenRenderer> renderer_, draft_renderer_;
  std::vector<char> touching_;                     // objects x objects, at the last control step
  std::array<std::vector<char>, 2> finger_touch_;  // per finger: objects it touches
  int tcp_ = -1, hand_body_ = -1;
  std::array<int, kArmJoints> qadr_{}, dadr_{};
  std::array<int, 2> finger_qadr_{}, finger_dadr_{}, finger_geom_{};
  int first_actuator_ = 0;
  Vec7 q_cmd_ = Vec7::Zero(), q_home_ = Vec7::Zero(), q_min_, q_max_;
  double finger_cmd_ = kFingerOpen;
  std::optional<Pose> target_;
  int held_ = -1;
  ArmTimings timings_;
};

absl::StatusOr<std::unique_ptr<ArmBackend>> MujocoArm::Create(const Scene& scene,
                                                              const ArmOptions& options) {
  std::unique_ptr<MujocoArm> arm(new MujocoArm());
  ROAR_RETURN_IF_ERROR(arm->Init(scene, options));
  return std::unique_ptr<ArmBackend>(std::move(arm));
}

absl::Status MujocoArm::Init(const Scene& scene, const ArmOptions& options) {
  InstallBoxBoxFilter();
  options_ = options;
  ROAR_ASSIGN_OR_RETURN(ModelFiles files, LoadModelFiles(options.model_dir));
  ROAR_ASSIGN_OR_RETURN(world_, BuildWorld(scene, files));

  char error[1000] = "";
  m_ = LoadModel(world_.xml, error, sizeof(error));
  if (m_ == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat("the simulated world does not load: ", error));
  }
  d_ = mj_makeData(m_);
  ik_ = mj_makeData(m_);

  // Arm, gripper and objects by name.
  for (int j = 0; j < kArmJoints; ++j) {
    int id = mj_name2id(m_, mjOBJ_JOINT, kJointNames[j]);
    if (id < 0)
      return absl::InvalidArgumentError(absl::StrCat("arm model lacks joint ", kJointNames[j]));
    qadr_[j] = m_->jnt_qposadr[id];
    dadr_[j] = m_->jnt_dofadr[id];
    q_min_[j] = m_->jnt_range[2 * id];
    q_max_[j] = m_->jnt_range[2 * id + 1];
  }
  const char* fingers[2] = {"finger_l", "finger_r"};
  for (int k = 0; k < 2; ++k) {
    int jid = mj_name2id(m_, mjOBJ_JOINT, fingers[k]);
    int gid = mj_name2id(m_, mjOBJ_GEOM, fingers[k]);
    if (jid < 0 || gid < 0) return absl::InvalidArgumentError("arm model lacks the fingers");
    finger_qadr_[k] = m_->jnt_qposadr[jid];
    finger_dadr_[k] = m_->jnt_dofadr[jid];
    finger_geom_[k] = gid;
  }
  tcp_ = mj_name2id(m_, mjOBJ_SITE, "tcp");
  hand_body_ = mj_name2id(m_, mjOBJ_BODY, "hand");
  int base = mj_name2id(m_, mjOBJ_BODY, "base");
  first_actuator_ = mj_name2id(m_, mjOBJ_ACTUATOR, "a1");
  if (tcp_ < 0 || hand_body_ < 0 || base < 0 || first_actuator_ < 0 ||
      m_->nu < first_actuator_ + 9) {
    return absl::InvalidArgumentError("arm model lacks the tcp site, hand, base or actuators");
  }
  // The arm's base goes where the scene puts the manipulator.
  for (int k = 0; k < 3; ++k) m_->body_pos[3 * base + k] = world_.base.position[k];
  for (int k = 0; k < 4; ++k) m_->body_quat[4 * base + k] = world_.base.orientation[k];
  // The arm alone for the reach checks, if its joints, dofs and TCP are the world's.
  reach_m_ = LoadModel(files.arm_xml, error, sizeof(error));
  if (reach_m_ != nullptr) {
    bool same = mj_name2id(reach_m_, mjOBJ_SITE, "tcp") == tcp_ &&
                mj_name2id(reach_m_, mjOBJ_BODY, "base") == base;
    for (int j = 0; j < kArmJoints && same; ++j) {
      int id = mj_name2id(reach_m_, mjOBJ_JOINT, kJointNames[j]);
      same =
          id >= 0 && reach_m_->jnt_qposadr[id] == qadr_[j] && reach_m_->jnt_dofadr[id] == dadr_[j];
    }
    for (int k = 0; k < 2 && same; ++k) {
      int id = mj_name2id(reach_m_, mjOBJ_JOINT, k == 0 ? "finger_l" : "finger_r");
      same = id >= 0 && reach_m_->jnt_qposadr[id] == finger_qadr_[k];
    }
    if (same) {
      for (int k = 0; k < 3; ++k) reach_m_->body_pos[3 * base + k] = world_.base.position[k];
      for (int k = 0; k < 4; ++k) reach_m_->body_quat[4 * base + k] = world_.base.orientation[k];
      reach_d_ = mj_makeData(reach_m_);
      ik_arm_ = mj_makeData(reach_m_);
    } else {
      mj_deleteModel(reach_m_);
      reach_m_ = nullptr;
    }
  }

  body_object_.assign(m_->nbody, -1);
  for (const WorldObject& o : world_.objects) {
    int idx = static_cast<int>(names_.size());
    names_.push_back(o.name);
    index_[o.name] = idx;
    if (o.manipulator) {
      manipulator_ = o.name;
      object_body_.push_back(-1);
      // Every body of the arm counts as the manipulator.
      for (int b = 1; b < m_->nbody; ++b) {
        if (m_->body_rootid[b] == base) body_object_[b] = idx;
      }
    } else {
      object_body_.push_back(mj_name2id(m_, mjOBJ_BODY, o.body().c_str()));
    }
    object_bodies_.emplace_back();
    for (const std::string& body : o.bodies) {
      int b = mj_name2id(m_, mjOBJ_BODY, body.c_str());
      object_bodies_.back().push_back(b);
      body_object_[b] = idx;
    }
    segment_welds_.emplace_back();
    for (const std::string& weld : o.segment_welds) {
      segment_welds_.back().push_back(mj_name2id(m_, mjOBJ_EQUALITY, weld.c_str()));
    }
    cuttable_.push_back(o.cuttable ? 1 : 0);
    // A scene attribute "slip_after" (seconds): the first grasp of the object lets go then.
    double slip = 0;
    if (const SceneObject* so = scene.Find(o.name); so != nullptr) {
      auto it = so->attributes.find("slip_after");
      if (it != so->attributes.end()) slip = std::max(0.0, it->second);
    }
    slip_after_.push_back(slip);
    slipped_.push_back(0);
    // A blunt blade passes through cuttable objects like any blade, but never parts them.
    for (const std::string& g : o.blunt ? std::vector<std::string>{} : o.blade_geoms) {
      blades_.push_back({idx, mj_name2id(m_, mjOBJ_GEOM, g.c_str())});
    }
    weld_.push_back(o.graspable ? mj_name2id(m_, mjOBJ_EQUALITY, ("grasp_" + o.name).c_str()) : -1);
  }
  is_blade_.assign(m_->ngeom, 0);
  for (const Blade& b : blades_) is_blade_[b.geom] = 1;
  blade_touch_.assign(m_->nbody, 0);
  int n = static_cast<int>(names_.size());
  touching_.assign(n * n, 0);
  for (auto& ft : finger_touch_) ft.assign(n, 0);

  // Home posture: elbow up, the gripper pointing down 45 cm in front of the base and 25 cm
  // above it, found by the IK from a bent seed.
  q_home_ << 0, 0.8, 0, -1.6, 0, 0.75, 0;
  q_cmd_ = q_home_;
  Eigen::Quaterniond base_q = ToEigen(world_.base.orientation);
  Eigen::Vector3d home =
      Eigen::Vector3d(world_.base.position[0], world_.base.position[1], world_.base.position[2]) +
      base_q * Eigen::Vector3d(0.45, 0, 0.25);
  Eigen::Quaterniond down = base_q * Eigen::Quaterniond(0, 1, 0, 0);
  Pose home_pose;
  home_pose.position = {home.x(), home.y(), home.z()};
  home_pose.orientation = {down.w(), down.x(), down.y(), down.z()};
  SolveIk(home_pose, 200);
  q_home_ = q_cmd_;
  for (int j = 0; j < kArmJoints; ++j) d_->qpos[qadr_[j]] = q_cmd_[j];
  for (int k = 0; k < 2; ++k) d_->qpos[finger_qadr_[k]] = kFingerOpen;
  mj_forward(m_, d_);
  target_ = home_pose;
  int settle = static_cast<int>(std::ceil(options.settle_time / control_period()));
  for (int s = 0; s < settle; ++s) {
    auto more = ControlStep(nullptr, {});
    if (!more.ok()) return more.status();
  }
  return absl::OkStatus();
}

absl::StatusOr<ObjectInfo> MujocoArm::Object(std::string_view name) const {
  int idx = IndexOf(name);
  if (idx < 0) return absl::NotFoundError(absl::StrCat("no object '", std::string(name), "'"));
  const WorldObject& w = world_.objects[idx];
  ObjectInfo info;
  info.name = w.name;
  info.category = w.category;
  info.graspable = w.graspable;
  info.container = w.container;
  info.fixed = w.fixed;
  info.cuttable = w.cuttable;
  int b = object_body_[idx];
  if (b < 0) {
    info.pose = HandPose();
    info.min = info.max = info.grasp = info.tool = info.pose.position;
    return info;
  }
  const mjtNum* p = d_->xpos + 3 * b;
  const mjtNum* q = d_->xquat + 4 * b;
  const mjtNum* r = d_->xmat + 9 * b;
  info.pose.position = {p[0], p[1], p[2]};
  info.pose.orientation = {q[0], q[1], q[2], q[3]};
  // Bounds from the geoms' world extents, over every part.
  Vec3 lo = {1e9, 1e9, 1e9}, hi = {-1e9, -1e9, -1e9};
  for (int g = 0; g < m_->ngeom; ++g) {
    if (body_object_[m_->geom_bodyid[g]] != idx) continue;
    const mjtNum* s = m_->geom_size + 3 * g;
    const mjtNum* gr = d_->geom_xmat + 9 * g;
    const mjtNum* gp = d_->geom_xpos + 3 * g;
    for (int i = 0; i < 3; ++i) {
      double e = 0;
      switch (m_->geom_type[g]) {
        case mjGEOM_SPHERE:
          e = s[0];
          break;
        case mjGEOM_CAPSULE:
          e = std::abs(gr[3 * i + 2]) * s[1] + s[0];
          break;
        case mjGEOM_CYLINDER:
          e = (std::abs(gr[3 * i]) + std::abs(gr[3 * i + 1])) * s[0] +
              std::abs(gr[3 * i + 2]) * s[1];
          break;
        default:
          e = std::abs(gr[3 * i]) * s[0] + std::abs(gr[3 * i + 1]) * s[1] +
              std::abs(gr[3 * i + 2]) * s[2];
      }
      lo[i] = std::min(lo[i], gp[i] - e);
      hi[i] = std::max(hi[i], gp[i] + e);
    }
  }
  info.min = lo;
  info.max = hi;
  for (int part : object_bodies_[idx]) {
    // The part's centre of mass: a root body's frame is the object's, not its first part's.
    info.parts.push_back({d_->xipos[3 * part], d_->xipos[3 * part + 1], d_->xipos[3 * part + 2]});
  }
  if (!segment_welds_[idx].empty()) {
    for (int weld : segment_welds_[idx]) info.pieces += m_->eq_active[weld] ? 0 : 1;
  } else {
    info.pieces = static_cast<int>(object_bodies_[idx].size());
  }
  auto to_world = [&](const Vec3& v) {
    Vec3 out;
    for (int i = 0; i < 3; ++i)
      out[i] = p[i] + r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2];
    return out;
  };
  info.grasp = to_world(w.grasp);
  info.tool = std::isnan(w.tool[0]) ? Vec3{0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]}
                                    : to_world(w.tool);
  double norm = std::sqrt(w.tool_axis[0] * w.tool_axis[0] + w.tool_axis[1] * w.tool_axis[1] +
                          w.tool_axis[2] * w.tool_axis[2]);
  for (int i = 0; i < 3; ++i) {
    info.tool_axis[i] = (r[3 * i] * w.tool_axis[0] + r[3 * i + 1] * w.tool_axis[1] +
                         r[3 * i + 2] * w.tool_axis[2]) /
                        std::max(norm, 1e-9);
  }
  // Heading of the body's long axis (its x axis turned by axis_yaw) about the vertical.
  double ca = std::cos(w.axis_yaw), sa = std::sin(w.axis_yaw);
  info.yaw = std::atan2(r[3] * ca + r[4] * sa, r[0] * ca + r[1] * sa);
  return info;
}

Pose MujocoArm::HandPose() const {
  Pose pose;
  const mjtNum* p = d_->site_xpos + 3 * tcp_;
  pose.position = {p[0], p[1], p[2]};
  mjtNum q[4];
  mju_mat2Quat(q, d_->site_xmat + 9 * tcp_);
  pose.orientation = {q[0], q[1], q[2], q[3]};
  return pose;
}

bool MujocoArm::Touching(std::string_view a, std::string_view b) const {
  int i = IndexOf(a), j = IndexOf(b);
  if (i < 0 || j < 0) return false;
  return touching_[i * names_.size() + j] != 0;
}

void MujocoArm::SolveIk(const Pose& target, int iterations) {
  auto start = Clock::now();
  if (reach_m_ != nullptr) {
    // The arm alone computes the world's chain to the bit (checked over the salad experiments
    // and fault scenes), provided its fingers stand where the world's scratch data has them: they
    // do not move the TCP, but they take part in the arm's centre of mass, which enters the
    // Jacobian's rounding.
    for (int k = 0; k < 2; ++k) ik_arm_->qpos[finger_qadr_[k]] = ik_->qpos[finger_qadr_[k]];
    IkIterations(reach_m_, ik_arm_, target, iterations, &q_cmd_, /*measure=*/false);
  } else {
    IkIterations(m_, ik_, target, iterations, &q_cmd_, /*measure=*/false);
  }
  timings_.ik += Seconds(start);
}

std::pair<double, double> MujocoArm::IkIterations(const mjModel* m, mjData* d, const Pose& target,
                                                  int iterations, Vec7* q, bool measure) const {
  Eigen::Vector3d goal(target.position[0], target.position[1], target.position[2]);
  Eigen::Quaterniond goal_q = ToEigen(target.orientation).normalized();
  Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor> jacp(3, m->nv), jacr(3, m->nv);
  Eigen::Matrix<double, 6, kArmJoints> jac;
  Eigen::Matrix<double, 6, 1> err = Eigen::Matrix<double, 6, 1>::Zero();
  // With `measure`, one more forward pass than iterations: the last measures the result.
  for (int it = 0; it < iterations + (measure ? 1 : 0); ++it) {
    for (int j = 0; j < kArmJoints; ++j) d->qpos[qadr_[j]] = (*q)[j];
    mj_kinematics(m, d);
    mj_comPos(m, d);
    Eigen::Vector3d pos(d->site_xpos[3 * tcp_], d->site_xpos[3 * tcp_ + 1],
                        d->site_xpos[3 * tcp_ + 2]);
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> rot(d->site_xmat + 9 * tcp_);
    Eigen::Quaterniond cur(rot);
    Eigen::Quaterniond dq = goal_q * cur.conjugate();
    if (dq.w() < 0) dq.coeffs() *= -1;
    Eigen::AngleAxisd aa(dq);
    err.head<3>() = goal - pos;
    err.tail<3>() = aa.angle() * aa.axis();
    if (it == iterations) break;
    mj_jacSite(m, d, jacp.data(), jacr.data(), tcp_);
    for (int j = 0; j < kArmJoints; ++j) {
      jac.block<3, 1>(0, j) = jacp.col(dadr_[j]);
      jac.block<3, 1>(3, j) = jacr.col(dadr_[j]);
    }
    Eigen::Matrix<double, 6, 6> jjt = jac * jac.transpose();
    jjt.diagonal().array() += kIkDamping * kIkDamping;
    Eigen::Matrix<double, kArmJoints, 6> pinv =
        jac.transpose() * jjt.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
    Vec7 step = pinv * err;
    Eigen::Matrix<double, kArmJoints, kArmJoints> null =
        Eigen::Matrix<double, kArmJoints, kArmJoints>::Identity() - pinv * jac;
    step += null * (kNullGain * (q_home_ - *q));
    step = step.cwiseMax(-0.2).cwiseMin(0.2);
    *q = (*q + step).cwiseMax(q_min_).cwiseMin(q_max_);
  }
  return {err.head<3>().norm(), err.tail<3>().norm()};
}

absl::StatusOr<ReachCheck> MujocoArm::CheckReach(const Pose& target) const {
  constexpr double kPositionTolerance = 0.01;    // m
  constexpr double kOrientationTolerance = 0.2;  // rad
  constexpr double kPenetration = 0.003;         // m into a fixed object counts as hitting it
  constexpr int kIterations = 300;
  // From the current command, from the home posture and from the home posture turned towards
  // the target; the best of the three.
  // The arm alone where the world has it, its fingers as they are now.
  const mjModel* m = reach_m_ != nullptr ? reach_m_ : m_;
  mjData* d = reach_m_ != nullptr ? reach_d_ : ik_;
  for (int k = 0; k < 2; ++k) d->qpos[finger_qadr_[k]] = d_->qpos[finger_qadr_[k]];
  Vec7 best_q = q_cmd_;
  std::pair<double, double> best = IkIterations(m, d, target, kIterations, &best_q);
  // ... and from the home posture, turned at the base towards the target.
  Eigen::Vector3d to = ToEigen(world_.base.orientation).conjugate() *
                       Eigen::Vector3d(target.position[0] - world_.base.position[0],
                                       target.position[1] - world_.base.position[1],
                                       target.position[2] - world_.base.position[2]);
  Vec7 turned = q_home_;
  turned[0] = std::clamp(std::atan2(to.y(), to.x()), q_min_[0], q_max_[0]);
  for (const Vec7& seed : {q_home_, turned}) {
    Vec7 q = seed;
    std::pair<double, double> from_seed = IkIterations(m, d, target, kIterations, &q);
    if (from_seed.first < best.first) {
      best = from_seed;
      best_q = q;
    }
  }
  ReachCheck out;
  out.residual = best.first;
  if (best.first > kPositionTolerance || best.second > kOrientationTolerance) {
    std::string limits;
    for (int j = 0; j < kArmJoints; ++j) {
      if (best_q[j] <= q_min_[j] + 1e-3 || best_q[j] >= q_max_[j] - 1e-3) {
        absl::StrAppend(&limits, limits.empty() ? "" : ", ", kJointNames[j]);
      }
    }
    out.reason = best.first > kPositionTolerance
                     ? absl::StrCat("out of reach: the inverse kinematics ends ",
                                    absl::StrFormat("%.2f", best.first), " m from it")
                     : absl::StrCat("the gripper cannot point down there (",
                                    absl::StrFormat("%.2f", best.second), " rad off)");
    if (!limits.empty()) absl::StrAppend(&out.reason, "; joints at their limits: ", limits);
    return out;
  }
  // The configuration found, with every object where it is now: does the arm sink into a fixed
  // object (the table)?
  for (int k = 0; k < m_->nq; ++k) ik_->qpos[k] = d_->qpos[k];
  for (int j = 0; j < kArmJoints; ++j) ik_->qpos[qadr_[j]] = best_q[j];
  mj_kinematics(m_, ik_);
  mj_collision(m_, ik_);
  int hand = IndexOf(manipulator_);
  for (int c = 0; c < ik_->ncon; ++c) {
    const mjContact& con = ik_->contact[c];
    if (con.dist > -kPenetration) continue;
    int a = body_object_[m_->geom_bodyid[con.geom1]];
    int b = body_object_[m_->geom_bodyid[con.geom2]];
    if (a != hand) std::swap(a, b);
    if (a != hand || b < 0 || !world_.objects[b].fixed) continue;
    out.reason = absl::StrCat("the arm hits the ", names_[b], " (",
                              absl::StrFormat("%.1f", -con.dist * 1000), " mm deep)");
    return out;
  }
  out.reachable = true;
  return out;
}

absl::StatusOr<bool> MujocoArm::ControlStep(const StepMonitor& monitor, std::stop_token stop) {
  if (stop.stop_requested()) return absl::CancelledError("the motion was stopped");
  if (target_) SolveIk(*target_, kIkIterations);
  for (int j = 0; j < kArmJoints; ++j) d_->ctrl[first_actuator_ + j] = q_cmd_[j];
  d_->ctrl[first_actuator_ + 7] = finger_cmd_;
  d_->ctrl[first_actuator_ + 8] = finger_cmd_;
  auto start = Clock::now();
  for (int s = 0; s < kSubsteps; ++s) {
    // Gravity and Coriolis compensation of the arm and fingers.
    for (int j = 0; j < kArmJoints; ++j) d_->qfrc_applied[dadr_[j]] = d_->qfrc_bias[dadr_[j]];
    for (int k = 0; k < 2; ++k) {
      d_->qfrc_applied[finger_dadr_[k]] = d_->qfrc_bias[finger_dadr_[k]];
    }
    for (const Disturbance& dist : options_.disturbances) {
      int idx = IndexOf(dist.object);
      if (idx < 0 || object_body_[idx] < 0) continue;
      bool on = d_->time >= dist.start && d_->time < dist.start + dist.duration;
      for (int k = 0; k < 3; ++k)
        d_->xfrc_applied[6 * object_body_[idx] + k] = on ? dist.force[k] : 0;
    }
    mj_step(m_, d_);
  }
  timings_.physics += Seconds(start);
  ReadContacts();
  if (!blades_.empty()) Cut();
  if (held_ >= 0 && slip_after_[held_] > 0 && !slipped_[held_] &&
      d_->time - grasped_at_ >= slip_after_[held_]) {
    // The grasp slips (fault injection): the weld lets go and the fingers open.
    m_->eq_active[weld_[held_]] = 0;
    slipped_[held_] = 1;
    held_ = -1;
    finger_cmd_ = kFingerOpen;
  }
  ++timings_.control_steps;
  if (d_->warning[mjWARN_BADQACC].number > 0) {
    return absl::InternalError("the simulation became unstable (bad accelerations)");
  }
  return monitor ? monitor() : true;
}

void MujocoArm::ReadContacts() {
  auto start = Clock::now();
  std::fill(touching_.begin(), touching_.end(), 0);
  for (auto& ft : finger_touch_) std::fill(ft.begin(), ft.end(), 0);
  std::fill(blade_touch_.begin(), blade_touch_.end(), 0);
  size_t n = names_.size();
  for (int c = 0; c < d_->ncon; ++c) {
    const mjContact& con = d_->contact[c];
    if (con.dist > kTouchDistance) continue;
    if (is_blade_[con.geom1]) blade_touch_[m_->geom_bodyid[con.geom2]] = 1;
    if (is_blade_[con.geom2]) blade_touch_[m_->geom_bodyid[con.geom1]] = 1;
    int a = body_object_[m_->geom_bodyid[con.geom1]];
    int b = body_object_[m_->geom_bodyid[con.geom2]];
    if (a < 0 || b < 0 || a == b) continue;
    touching_[a * n + b] = touching_[b * n + a] = 1;
    for (int k = 0; k < 2; ++k) {
      if (con.geom1 == finger_geom_[k]) finger_touch_[k][b] = 1;
      if (con.geom2 == finger_geom_[k]) finger_touch_[k][a] = 1;
    }
  }
  timings_.contacts += Seconds(start);
}

void MujocoArm::Cut() {
  size_t n = names_.size();
  int hand = IndexOf(manipulator_);
  for (const Blade& blade : blades_) {
    // Through to the support: the cutter touches something that is neither cut nor the hand.
    bool through = false;
    for (size_t j = 0; j < n && !through; ++j) {
      through = static_cast<int>(j) != blade.object && static_cast<int>(j) != hand &&
                !cuttable_[j] && touching_[blade.object * n + j];
    }
    if (!through) continue;
    // The blade's plane: its normal is the geom's thinnest axis.
    const mjtNum* size = m_->geom_size + 3 * blade.geom;
    int thin = size[0] <= size[1] ? (size[0] <= size[2] ? 0 : 2) : (size[1] <= size[2] ? 1 : 2);
    const mjtNum* gp = d_->geom_xpos + 3 * blade.geom;
    const mjtNum* gr = d_->geom_xmat + 9 * blade.geom;
    for (size_t o = 0; o < n; ++o) {
      const std::vector<int>& bodies = object_bodies_[o];
      const std::vector<int>& welds = segment_welds_[o];
      // The joint nearest to the blade's plane among those next to a segment it touches.
      int best = -1;
      double best_distance = 1e9;
      for (size_t k = 0; k < welds.size(); ++k) {
        int b0 = bodies[k], b1 = bodies[k + 1];
        if (!m_->eq_active[welds[k]] || (!blade_touch_[b0] && !blade_touch_[b1])) continue;
        // Segment centres are the bodies' centres of mass (a root body's frame is the object's).
        const mjtNum* c0 = d_->xipos + 3 * b0;
        const mjtNum* c1 = d_->xipos + 3 * b1;
        double spacing = 0, distance = 0;
        for (int i = 0; i < 3; ++i) {
          distance += (0.5 * (c0[i] + c1[i]) - gp[i]) * gr[3 * i + thin];
          spacing += (c1[i] - c0[i]) * (c1[i] - c0[i]);
        }
        distance = std::abs(distance);
        if (distance < 0.4 * std::sqrt(spacing) && distance < best_distance) {
          best = static_cast<int>(k);
          best_distance = distance;
        }
      }
      if (best >= 0) m_->eq_active[welds[best]] = 0;
    }
  }
}

absl::Status MujocoArm::Follow(std::span<const Pose> path, const StepMonitor& monitor,
                               std::stop_token stop) {
  for (const Pose& pose : path) {
    target_ = pose;
    ROAR_ASSIGN_OR_RETURN(bool more, ControlStep(monitor, stop));
    if (!more) break;
  }
  return absl::OkStatus();
}

absl::Status MujocoArm::Wait(double seconds, const StepMonitor& monitor, std::stop_token stop) {
  int steps = static_cast<int>(std::lround(seconds / control_period()));
  for (int s = 0; s < steps; ++s) {
    ROAR_ASSIGN_OR_RETURN(bool more, ControlStep(monitor, stop));
    if (!more) break;
  }
  return absl::OkStatus();
}

absl::Status MujocoArm::Grasp(std::string_view object, const StepMonitor& monitor,
                              std::stop_token stop) {
  int idx = IndexOf(object);
  if (idx < 0) return absl::NotFoundError(absl::StrCat("no object '", std::string(object), "'"));
  double step = kFingerSpeed * control_period();
  int after_closed = 0;
  while (true) {
    bool caught = finger_touch_[0][idx] && finger_touch_[1][idx];
    if (caught && weld_[idx] >= 0) {
      // Hold what the fingers caught: squeeze a little and weld it to the hand where it is.
      double q = std::min(d_->qpos[finger_qadr_[0]], d_->qpos[finger_qadr_[1]]);
      finger_cmd_ = std::max(0.0, q - kSqueeze);
      int b = object_body_[idx];
      mjtNum* data = m_->eq_data + mjNEQDATA * weld_[idx];
      Eigen::Vector3d ph(d_->xpos + 3 * hand_body_), po(d_->xpos + 3 * b);
      Eigen::Quaterniond qh(d_->xquat[4 * hand_body_], d_->xquat[4 * hand_body_ + 1],
                            d_->xquat[4 * hand_body_ + 2], d_->xquat[4 * hand_body_ + 3]);
      Eigen::Quaterniond qo(d_->xquat[4 * b], d_->xquat[4 * b + 1], d_->xquat[4 * b + 2],
                            d_->xquat[4 * b + 3]);
      Eigen::Vector3d rel_p = qh.conjugate() * (po - ph);
      Eigen::Quaterniond rel_q = qh.conjugate() * qo;
      for (int k = 0; k < 3; ++k) data[k] = 0;  // anchor: the object's origin
      for (int k = 0; k < 3; ++k) data[3 + k] = rel_p[k];
      data[6] = rel_q.w();
      data[7] = rel_q.x();
      data[8] = rel_q.y();
      data[9] = rel_q.z();
      m_->eq_active[weld_[idx]] = 1;
      held_ = idx;
      grasped_at_ = d_->time;
      return Wait(0.1, monitor, stop);
    }
    if (finger_cmd_ <= 0 && ++after_closed > 20) return absl::OkStatus();
    finger_cmd_ = std::max(0.0, finger_cmd_ - step);
    ROAR_ASSIGN_OR_RETURN(bool more, ControlStep(monitor, stop));
    if (!more) return absl::OkStatus();
  }
}

absl::Status MujocoArm::Release(const StepMonitor& monitor, std::stop_token stop) {
  if (held_ >= 0) m_->eq_active[weld_[held_]] = 0;
  held_ = -1;
  double step = kFingerSpeed * control_period();
  while (finger_cmd_ < kFingerOpen) {
    finger_cmd_ = std::min(kFingerOpen, finger_cmd_ + step);
    ROAR_ASSIGN_OR_RETURN(bool more, ControlStep(monitor, stop));
    if (!more) return absl::OkStatus();
  }
  return Wait(0.1, monitor, stop);
}

absl::Status MujocoArm::Close(const StepMonitor& monitor, std::stop_token stop) {
  double step = kFingerSpeed * control_period();
  while (finger_cmd_ > 0) {
    finger_cmd_ = std::max(0.0, finger_cmd_ - step);
    ROAR_ASSIGN_OR_RETURN(bool more, ControlStep(monitor, stop));
    if (!more) return absl::OkStatus();
  }
  return Wait(0.1, monitor, stop);
}

absl::StatusOr<Image> MujocoArm::Snapshot(const CameraView& view) {
  std::unique_ptr<OffscreenRenderer>& renderer = view.draft ? draft_renderer_ : renderer_;
  if (renderer == nullptr) {
    ROAR_ASSIGN_OR_RETURN(renderer, OffscreenRenderer::Create(m_, view.draft));
  }
  return renderer->Render(m_, d_, view);
}

const ArmRegistrar kMujocoArm("mujoco", &MujocoArm::Create);

}  // namespace
}  // namespace roar::exec
