// The FSM executor: binds roles, checks the first SEC column, runs each column transition's
// primitives on the arm while watching the touching relations, and reports.
#include "roar/exec/executor.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "roar/exec/effects.h"

namespace roar::exec {
namespace {

using Quat = std::array<double, 4>;

constexpr double kMinChange = 0.03;  // s: shorter relation changes are chatter in ObservedSec
// s: a change that reverts within this long is chatter too (pieces bouncing as they land); a
// short state that leads on to a new one is an event (a release right after a put).
constexpr double kMaxFlicker = 0.1;

// Hand orientation pointing down with the fingers closing across heading `yaw`.
Quat DownWithYaw(double yaw) { return {0, std::cos(yaw / 2), std::sin(yaw / 2), 0}; }

// Heading of the hand's x axis about the vertical.
double YawOf(const Quat& q) {
  double w = q[0], x = q[1], y = q[2], z = q[3];
  return std::atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z));
}

Quat Slerp(const Quat& a, Quat b, double t) {
  double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (dot < 0) {
    for (double& v : b) v = -v;
    dot = -dot;
  }
  Quat out;
  if (dot > 0.9995) {
    for (int k = 0; k < 4; ++k) out[k] = a[k] + t * (b[k] - a[k]);
  } else {
    double theta = std::acos(dot), s = std::sin(theta);
    double wa = std::sin((1 - t) * theta) / s, wb = std::sin(t * theta) / s;
    for (int k = 0; k < 4; ++k) out[k] = wa * a[k] + wb * b[k];
  }
  double n = std::sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
  for (double& v : out) v /= n;
  return out;
}

double MinimumJerk(double u) { return u * u * u * (10 - 15 * u + 6 * u * u); }

double Distance(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

Eigen::Quaterniond ToEigen(const Quat& q) { return Eigen::Quaterniond(q[0], q[1], q[2], q[3]); }
Quat FromEigen(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }
Eigen::Vector3d ToEigen(const Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }
Vec3 FromEigen(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// One execution of one action.
class Execution {
 public:
  Execution(const ActionLibrary& library, ArmBackend& arm, const ExecutorOptions& options,
            const ActionCall& call, std::stop_token stop)
      : library_(library), arm_(arm), options_(options), stop_(std::move(stop)) {
    report_.call = call;
  }

  ExecutionReport Run() {
    Event(FsmState::kWaitForCommand, report_.call.ToString());
    if (absl::Status s = CheckComponents(); !s.ok()) return Fail(s);
    if (absl::Status s = Init(); !s.ok()) return Fail(s);
    for (col_ = 0; col_ + 1 < action_->sec.columns(); ++col_) {
      Event(FsmState::kGoToNextColumn, absl::StrCat("to column ", col_ + 2));
      reached_ = false;
      for (const Primitive& p : action_->transitions[col_]) {
        prim_ = &p;
        Event(FsmState::kSelectPrimitive, p.name);
        Event(FsmState::kExecutePrimitive, p.name);
        if (absl::Status s = ExecutePrimitive(p); !s.ok()) return Fail(s);
        if (!error_.ok()) return Fail(error_);
        Event(FsmState::kPrimitiveFinished, p.name);
      }
      prim_ = nullptr;
    }
    Event(FsmState::kActionDone, "");
    report_.final_state = FsmState::kActionDone;
    return std::move(report_);
  }

 private:
  void Event(FsmState state, std::string detail) {
    report_.events.push_back(
        {arm_.time(), state, col_ + 1, prim_ ? prim_->name : "", std::move(detail)});
    report_.final_state = state;
  }

  void AddColumn(const ColumnObservation& c) {
    report_.columns.push_back(c);
    if (options_.on_column) options_.on_column(c);
  }

  ExecutionReport Fail(const absl::Status& s) {
    report_.status = s;
    Event(FsmState::kError, std::string(s.message()));
    return std::move(report_);
  }

  // Binds the operator's arguments to roles and checks the objects are in the world.
  absl::Status CheckComponents() {
    Event(FsmState::kCheckComponents, "");
    const ActionCall& call = report_.call;
    action_ = library_.Find(call.name);
    if (action_ == nullptr) {
      std::vector<std::string> names;
      for (const auto* a : library_.actions()) names.push_back(a->name);
      return absl::NotFoundError(absl::StrCat(call.ToString(), ": no action '", call.name,
                                              "' in the library (", absl::StrJoin(names, ", "),
                                              ")"));
    }
    report_.expected_sec = action_->sec;
    if (call.arguments.size() != action_->parameters.size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          call.ToString(), ": ", call.name, " takes ", action_->parameters.size(), " arguments (",
          absl::StrJoin(action_->parameters, ", "), "), got ", call.arguments.size()));
    }
    const auto& objects = arm_.objects();
    for (int r = 0; r < kRoleCount; ++r) {
      const RoleBinding& b = action_->roles[r];
      std::string& name = report_.roles[r];
      if (b.parameter >= 0) {
        name = call.arguments[b.parameter];
        if (std::find(objects.begin(), objects.end(), name) == objects.end()) {
          return absl::NotFoundError(absl::StrCat(call.ToString(), ": the ",
                                                  std::string(RoleName(Role(r))), " '", name,
                                                  "' is not in the scene"));
        }
      } else if (!b.category.empty()) {
        for (const auto& o : objects) {
          auto info = arm_.Object(o);
          if (info.ok() && (info->category == b.category ||
                            (b.category == "manipulator" && o == arm_.manipulator()))) {
            name = o;
            break;
          }
        }
        if (name.empty()) {
          return absl::NotFoundError(absl::StrCat(call.ToString(), ": no object of category '",
                                                  b.category, "' for the ",
                                                  std::string(RoleName(Role(r))), " role"));
        }
      }
    }
    if (report_.roles[0] != arm_.manipulator()) {
      return absl::InvalidArgumentError(absl::StrCat(call.ToString(), ": the manipulator '",
                                                     report_.roles[0], "' is not the arm ('",
                                                     arm_.manipulator(), "')"));
    }
    for (int r = 1; r < kRoleCount; ++r) {
      if (report_.roles[r].empty()) continue;
      auto info = arm_.Object(report_.roles[r]);
      if (!info.ok()) return info.status();
      initial_[r] = *info;
    }
    // What lies in the container whose contents count as part of it (the salad a spoon stirs).
    if (action_->contents_role) {
      int c = static_cast<int>(*action_->contents_role);
      if (!report_.roles[c].empty() && initial_[c].container) {
        for (const std::string& o : arm_.objects()) {
          bool role_object = std::find(report_.roles.begin(), report_.roles.end(), o) !=
                             report_.roles.end();
          if (role_object) continue;
          auto info = arm_.Object(o);
          if (info.ok() && PartsInside(initial_[c], *info) > 0) contents_.push_back(o);
        }
      }
    }
    return absl::OkStatus();
  }

  // The current column must be the SEC's first.
  absl::Status Init() {
    Event(FsmState::kInit, "");
    cmd_ = arm_.HandPose();
    // Let the relations be read over a few control steps before judging them.
    expect_ = Expect::kStay;
    checking_ = false;
    absl::Status s = arm_.Wait(
        options_.stable_steps * arm_.control_period() + 1e-9, [this] { return OnStep(); }, stop_);
    if (!s.ok()) return s;
    stable_ = Raw();
    const Relations& first = action_->sec.column(0);
    bool ok = RelationsMatch(first, stable_);
    AddColumn({1, first, stable_, arm_.time(), ok});
    if (!ok) return RelationError(absl::StatusCode::kFailedPrecondition, 0, first, "Init");
    checking_ = true;
    return absl::OkStatus();
  }

  // The role relations now, from the arm's contacts.
  Relations Raw() const {
    Relations rel{};
    for (int r = 0; r < kPairCount; ++r) {
      const std::string& a = report_.roles[static_cast<int>(kRowRoles[r][0])];
      const std::string& b = report_.roles[static_cast<int>(kRowRoles[r][1])];
      if (a.empty() || b.empty()) {
        rel[r] = Relation::kAbsent;
      } else {
        bool touching = arm_.Touching(a, b);
        // The primary touching what lies in the container touches the container.
        if (!touching && !contents_.empty() && kRowRoles[r][0] == Role::kPrimary &&
            kRowRoles[r][1] == *action_->contents_role) {
          for (const std::string& c : contents_) touching = touching || arm_.Touching(a, c);
        }
        rel[r] = touching ? Relation::kTouching : Relation::kNotTouching;
      }
    }
    return rel;
  }

  absl::Status RelationError(absl::StatusCode code, int column, const Relations& expected,
                             const std::string& where) {
    report_.error_column = column + 1;
    report_.error_expected = expected;
    report_.error_observed = stable_;
    std::vector<std::string> diffs;
    for (int r : MismatchedRows(expected, stable_)) {
      diffs.push_back(absl::StrCat(RowName(r), " (",
                                   report_.roles[static_cast<int>(kRowRoles[r][0])], "-",
                                   report_.roles[static_cast<int>(kRowRoles[r][1])], ") expected ",
                                   std::string(1, RelationChar(expected[r])), ", observed ",
                                   std::string(1, RelationChar(stable_[r]))));
    }
    return absl::Status(code, absl::StrCat(report_.call.ToString(), ": column ", column + 1, " (",
                                           where, "): ", absl::StrJoin(diffs, "; "), " [expected ",
                                           RelationsString(expected), ", observed ",
                                           RelationsString(stable_), "]"));
  }

  // After every control step: record, debounce, and check the relations against what the
  // running primitive expects. Returns false to stop the motion.
  bool OnStep() {
    Relations raw = Raw();
    double t = arm_.time();
    report_.graphs.push_back({t, raw});
    Pose hand = arm_.HandPose();
    Vec3 tool = hand.position;
    if (auto held = arm_.Held()) {
      if (auto h = arm_.Object(*held); h.ok()) tool = h->tool;
    }
    report_.trajectory.push_back(
        {t, col_ + 1, prim_ ? prim_->name : "", hand, cmd_.position, arm_.GripperOpening(), tool});
    if (options_.on_control_step) {
      options_.on_control_step(
          {t, col_ + 1, action_ != nullptr ? action_->sec.columns() : 0,
           prim_ != nullptr ? std::string_view(prim_->name) : std::string_view()});
    }
    if (raw == candidate_) {
      ++candidate_steps_;
    } else {
      candidate_ = raw;
      candidate_steps_ = 1;
    }
    // A primitive may ask for a longer persistence (pieces bouncing as they land).
    int needed = options_.stable_steps;
    if (prim_ != nullptr && prim_->debounce > 0) {
      needed = std::max(needed, static_cast<int>(std::ceil(prim_->debounce / arm_.control_period())));
    }
    if (candidate_steps_ >= needed) stable_ = candidate_;
    if (!checking_ || !error_.ok()) return error_.ok();
    const Relations& now = action_->sec.column(col_);
    const Relations& next = action_->sec.column(col_ + 1);
    bool at_now = RelationsMatch(now, stable_), at_next = RelationsMatch(next, stable_);
    switch (expect_) {
      case Expect::kStay:
        if (!at_now) {
          error_ = RelationError(absl::StatusCode::kAborted, col_, now,
                                 absl::StrCat(prim_->name, ": unexpected change"));
        }
        break;
      case Expect::kUntil:
      case Expect::kThrough: {
        // The next column counts once it has held for the primitive's `hold` seconds.
        if (!at_next) {
          next_since_ = -1;
        } else if (next_since_ < 0) {
          next_since_ = t;
        }
        bool arrived = at_next && t - next_since_ >= prim_->hold - 1e-9;
        if (arrived && !reached_) {
          reached_ = true;
          AddColumn({col_ + 2, next, stable_, t, true});
        }
        if (!at_now && !at_next && !prim_->transient) {
          error_ = RelationError(absl::StatusCode::kAborted, col_ + 1, next,
                                 absl::StrCat(prim_->name, ": unexpected change"));
        }
        if (expect_ == Expect::kUntil && arrived) return false;
        break;
      }
      case Expect::kAfter:
        if (!at_next) {
          error_ = RelationError(absl::StatusCode::kAborted, col_ + 1, next,
                                 absl::StrCat(prim_->name, ": unexpected change"));
        }
        break;
    }
    return error_.ok();
  }

  StepMonitor Monitor() {
    return [this] { return OnStep(); };
  }

  // Where the goal sends what moves (`moved`: the carried point or the hand, as commanded): a
  // point of the goal role's object plus the offsets, or `moved` plus the offset for the
  // manipulator.
  absl::StatusOr<Vec3> Target(const GoalSpec& g, const Vec3& moved) {
    if (g.role == Role::kManipulator) {
      return Vec3{moved[0] + g.offset[0], moved[1] + g.offset[1], moved[2] + g.offset[2]};
    }
    const std::string& name = report_.roles[static_cast<int>(g.role)];
    if (name.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(action_->source, ": primitive ", prim_->name,
                                                     " aims at the unbound ",
                                                     std::string(RoleName(g.role))));
    }
    bool initial = g.at.rfind("initial_", 0) == 0;
    ObjectInfo info = initial_[static_cast<int>(g.role)];
    if (!initial) {
      auto now = arm_.Object(name);
      if (!now.ok()) return now.status();
      info = *now;
    }
    std::string at = initial ? g.at.substr(8) : g.at;
    Vec3 c = {0.5 * (info.min[0] + info.max[0]), 0.5 * (info.min[1] + info.max[1]),
              0.5 * (info.min[2] + info.max[2])};
    Vec3 p = info.pose.position;
    if (at == "grasp") p = info.grasp;
    if (at == "tool") p = info.tool;
    if (at == "center") p = c;
    if (at == "top") p = {c[0], c[1], info.max[2]};
    if (at == "bottom") p = {c[0], c[1], info.min[2]};
    if (double dx = moved[0] - c[0], dy = moved[1] - c[1], d = std::hypot(dx, dy);
        at == "rim" && d > 1e-6) {
      // The point of the top's inscribed circle nearest to what moves.
      double radius = 0.5 * std::min(info.max[0] - info.min[0], info.max[1] - info.min[1]);
      p = {c[0] + radius * dx / d, c[1] + radius * dy / d, info.max[2]};
    }
    p[0] += g.along * std::cos(info.yaw);
    p[1] += g.along * std::sin(info.yaw);
    if (double dx = moved[0] - p[0], dy = moved[1] - p[1], d = std::hypot(dx, dy);
        g.toward != 0 && d > 1e-6) {
      p[0] += g.toward * dx / d;
      p[1] += g.toward * dy / d;
    }
    if (g.keep_xy) {
      p[0] = moved[0];
      p[1] = moved[1];
    }
    return Vec3{p[0] + g.offset[0], p[1] + g.offset[1], p[2] + g.offset[2]};
  }

  // The orientation a tilt turns the hand to: the held object (or the hand) back to its
  // orientation when the action began, turned about one of that orientation's axes.
  Quat Tilted(const Tilt& tilt, const Pose& hand) {
    Eigen::Quaterniond level = ToEigen(DownWithYaw(YawOf(cmd_.orientation)));
    Eigen::Quaterniond grip = Eigen::Quaterniond::Identity();  // the hand in the object's frame
    if (auto held = arm_.Held()) {
      auto now = arm_.Object(*held);
      for (int r = 1; r < kRoleCount && now.ok(); ++r) {
        if (report_.roles[r] != *held) continue;
        level = ToEigen(initial_[r].pose.orientation);
        grip = ToEigen(now->pose.orientation).conjugate() * ToEigen(hand.orientation);
        break;
      }
    }
    if (tilt.tool_down) {
      if (auto held = arm_.Held()) {
        auto now = arm_.Object(*held);
        if (now.ok()) {
          Eigen::Quaterniond turn = Eigen::Quaterniond::FromTwoVectors(ToEigen(now->tool_axis),
                                                                       Eigen::Vector3d(0, 0, -1));
          return FromEigen((turn * ToEigen(hand.orientation)).normalized());
        }
      }
      return cmd_.orientation;
    }
    Eigen::Vector3d axis = Eigen::Vector3d::Unit(tilt.axis);
    return FromEigen((level * Eigen::AngleAxisd(tilt.angle, axis) * grip).normalized());
  }

  // Pieces of the object of `role` now (0 if it has none).
  int Pieces(Role role) const {
    const std::string& name = report_.roles[static_cast<int>(role)];
    if (name.empty()) return 0;
    auto info = arm_.Object(name);
    return info.ok() ? info->pieces : 0;
  }

  absl::Status ExecutePrimitive(const Primitive& p) {
    int pieces_before = p.parts ? Pieces(*p.parts) : 0;
    absl::Status s = RunPrimitive(p);
    if (!s.ok() || !error_.ok() || !p.parts || !reached_) return s;
    if (int now = Pieces(*p.parts); now <= pieces_before) {
      Role role = *p.parts;
      report_.unparted = role;
      report_.error_column = col_ + 2;
      report_.error_expected = action_->sec.column(col_ + 1);
      report_.error_observed = stable_;
      error_ = absl::AbortedError(
          absl::StrCat(report_.call.ToString(), ": column ", col_ + 2, " (", p.name, "): the ",
                       std::string(RoleName(role)), " (", report_.roles[static_cast<int>(role)],
                       ") did not come apart: ", pieces_before,
                       pieces_before == 1 ? " piece" : " pieces", " before, ", now, " after"));
    }
    return s;
  }

  absl::Status RunPrimitive(const Primitive& p) {
    expect_ = p.expect;
    next_since_ = -1;
    absl::Status s;
    switch (p.type) {
      case PrimitiveType::kMove:
        s = Move(p);
        break;
      case PrimitiveType::kGrasp: {
        const std::string& name = report_.roles[static_cast<int>(p.object)];
        s = arm_.Grasp(name, Monitor(), stop_);
        break;
      }
      case PrimitiveType::kRelease:
        s = arm_.Release(Monitor(), stop_);
        break;
      case PrimitiveType::kClose:
        s = arm_.Close(Monitor(), stop_);
        break;
      case PrimitiveType::kWait:
        s = arm_.Wait(p.duration, Monitor(), stop_);
        break;
    }
    if (!s.ok() || !error_.ok()) return s;
    if (p.expect == Expect::kUntil && reached_) {
      // A guarded motion stopped at contact: hold where the hand is.
      cmd_.position = arm_.HandPose().position;
      expect_ = Expect::kAfter;
      return arm_.Follow(std::span<const Pose>(&cmd_, 1), Monitor(), stop_);
    }
    if (p.expect == Expect::kUntil || p.expect == Expect::kThrough) {
      // The motion is over; give the relations a moment to settle into the next column.
      const Relations& next = action_->sec.column(col_ + 1);
      int steps = static_cast<int>((options_.settle_timeout + p.hold) / arm_.control_period());
      // (Until the column counts as reached: matched for the primitive's `hold` seconds.)
      for (int i = 0; i < steps && !reached_ && error_.ok(); ++i) {
        if (absl::Status w = arm_.Wait(arm_.control_period(), Monitor(), stop_); !w.ok()) return w;
      }
      if (!error_.ok()) return absl::OkStatus();
      if (!reached_) {
        error_ = RelationError(absl::StatusCode::kAborted, col_ + 1, next,
                               absl::StrCat(p.name, ": expected relations not reached"));
        AddColumn({col_ + 2, next, stable_, arm_.time(), false});
      }
    }
    return absl::OkStatus();
  }

  absl::Status Move(const Primitive& p) {
    Pose hand = arm_.HandPose();
    // What moves: the held object's functional point when carried, as an offset in the hand's
    // frame, else the hand itself.
    Eigen::Vector3d lever = Eigen::Vector3d::Zero();
    if (p.goal.carried) {
      if (auto held = arm_.Held()) {
        auto h = arm_.Object(*held);
        if (h.ok()) {
          lever =
              ToEigen(hand.orientation).conjugate() * (ToEigen(h->tool) - ToEigen(hand.position));
        }
      }
    }
    Quat q0 = cmd_.orientation, q1 = cmd_.orientation;
    if (p.align_to) {
      const std::string& name = report_.roles[static_cast<int>(*p.align_to)];
      auto info = arm_.Object(name);
      if (!info.ok()) return info.status();
      // Grippers are symmetric: of the two headings across the object, take the nearer.
      double cur = YawOf(cmd_.orientation), yaw = info->yaw;
      while (yaw - cur > M_PI / 2) yaw -= M_PI;
      while (yaw - cur < -M_PI / 2) yaw += M_PI;
      q1 = DownWithYaw(yaw);
    }
    if (p.tilt) q1 = Tilted(*p.tilt, hand);
    Vec3 start = FromEigen(ToEigen(cmd_.position) + ToEigen(q0) * lever);
    auto goal = Target(p.goal, start);
    if (!goal.ok()) return goal.status();
    double dt = arm_.control_period();
    // A move that goes nowhere (only turning, say) with a point-to-point demonstration stays
    // put; replayed as demonstrated, the demonstration's path would wander off and back.
    const Dmp* dmp = &p.dmp;
    Dmp still = Dmp::Unforced(p.duration);
    if (Distance(start, *goal) < 1e-4 && Distance(p.dmp.demo_start(), p.dmp.demo_goal()) > 1e-3) {
      dmp = &still;
    }
    auto samples = dmp->Rollout(start, *goal, p.duration, dt);
    std::vector<Pose> path;
    path.reserve(samples.size());
    for (size_t i = 1; i < samples.size(); ++i) {
      Pose pose;
      pose.orientation = Slerp(q0, q1, MinimumJerk(static_cast<double>(i) / (samples.size() - 1)));
      // The hand pivots about the moved point.
      pose.position = FromEigen(ToEigen(samples[i].position) - ToEigen(pose.orientation) * lever);
      path.push_back(pose);
    }
    if (path.empty()) return absl::OkStatus();
    // cmd_ follows the path as it is commanded, so that records and anchors see it.
    size_t i = 0;
    absl::Status s = arm_.Follow(
        path,
        [&] {
          cmd_ = path[std::min(i++, path.size() - 1)];
          return OnStep();
        },
        stop_);
    return s;
  }

  const ActionLibrary& library_;
  ArmBackend& arm_;
  const ExecutorOptions& options_;
  std::stop_token stop_;
  ExecutionReport report_;
  const ActionDefinition* action_ = nullptr;
  std::array<ObjectInfo, kRoleCount> initial_;
  // Objects inside the action's contents role's container when the action began.
  std::vector<std::string> contents_;
  const Primitive* prim_ = nullptr;
  int col_ = 0;
  Expect expect_ = Expect::kStay;
  bool checking_ = false, reached_ = false;
  Relations stable_{}, candidate_{};
  double next_since_ = -1;  // since when the next column has been observed (-1: it is not)
  int candidate_steps_ = 0;
  absl::Status error_;
  Pose cmd_;
};

}  // namespace

std::string_view FsmStateName(FsmState state) {
  switch (state) {
    case FsmState::kWaitForCommand:
      return "WaitForCommand";
    case FsmState::kCheckComponents:
      return "CheckComponents";
    case FsmState::kInit:
      return "Init";
    case FsmState::kGoToNextColumn:
      return "GoToNextColumn";
    case FsmState::kSelectPrimitive:
      return "SelectPrimitive";
    case FsmState::kExecutePrimitive:
      return "ExecutePrimitive";
    case FsmState::kPrimitiveFinished:
      return "PrimitiveFinished";
    case FsmState::kActionDone:
      return "ActionDone";
    case FsmState::kError:
      return "Error";
  }
  return "?";
}

Sec ExecutionReport::ObservedSec() const {
  // Runs of equal relations, without the ones shorter than kMinChange (as ExtractSec).
  struct Run {
    Relations relations;
    double start, end;
  };
  std::vector<Run> runs;
  size_t i = 0;
  while (i < graphs.size()) {
    size_t j = i + 1;
    while (j < graphs.size() && graphs[j].relations == graphs[i].relations) ++j;
    double end = j < graphs.size() ? graphs[j].time : graphs.back().time;
    bool lasting = runs.empty() || j == graphs.size() || end - graphs[i].time >= kMinChange;
    if (lasting) {
      if (!runs.empty() && runs.back().relations == graphs[i].relations) {
        runs.back().end = end;
      } else {
        runs.push_back({graphs[i].relations, graphs[i].time, end});
      }
    } else if (!runs.empty()) {
      runs.back().end = end;
    }
    i = j;
  }
  // Flickers A B A with B shorter than kMaxFlicker become A.
  for (size_t k = 1; k + 1 < runs.size();) {
    if (runs[k - 1].relations == runs[k + 1].relations &&
        runs[k].end - runs[k].start < kMaxFlicker) {
      runs[k - 1].end = runs[k + 1].end;
      runs.erase(runs.begin() + static_cast<long>(k), runs.begin() + static_cast<long>(k) + 2);
      if (k > 1) --k;
    } else {
      ++k;
    }
  }
  std::vector<Relations> columns;
  for (const auto& r : runs) columns.push_back(r.relations);
  if (columns.empty()) return Sec();
  return Sec(std::move(columns));
}

bool ExecutionReport::AllColumnsObserved() const {
  if (expected_sec.columns() == 0) return false;
  for (int c = 1; c <= expected_sec.columns(); ++c) {
    bool seen = false;
    for (const auto& o : columns) seen = seen || (o.column == c && o.matched);
    if (!seen) return false;
  }
  return true;
}

Executor::Executor(const ActionLibrary& library, ArmBackend& arm, ExecutorOptions options)
    : library_(library), arm_(arm), options_(options) {}

ExecutionReport Executor::Execute(const ActionCall& call, std::stop_token stop) {
  return Execution(library_, arm_, options_, call, std::move(stop)).Run();
}

std::string TrajectoryCsv(const ExecutionReport& report) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(5);
  out << "time,column,primitive,x,y,z,qw,qx,qy,qz,target_x,target_y,target_z,gripper,tool_x,"
         "tool_y,tool_z\n";
  for (const auto& r : report.trajectory) {
    out << r.time << "," << r.column << "," << r.primitive;
    for (double v : r.hand.position) out << "," << v;
    for (double v : r.hand.orientation) out << "," << v;
    for (double v : r.target) out << "," << v;
    out << "," << r.gripper;
    for (double v : r.tool) out << "," << v;
    out << "\n";
  }
  return out.str();
}

std::string EventLogJson(const ExecutionReport& report) {
  using json = nlohmann::ordered_json;
  // Times rounded to 0.1 ms: the simulation clock is a sum of 2 ms steps.
  auto round_time = [](double t) { return std::round(t * 1e4) / 1e4; };
  json doc;
  doc["action"] = report.call.ToString();
  json roles = json::object();
  for (int r = 0; r < kRoleCount; ++r) {
    if (!report.roles[r].empty()) roles[std::string(RoleName(Role(r)))] = report.roles[r];
  }
  doc["roles"] = roles;
  doc["ok"] = report.status.ok();
  doc["state"] = std::string(FsmStateName(report.final_state));
  if (!report.status.ok()) {
    json e;
    e["code"] = absl::StatusCodeToString(report.status.code());
    e["message"] = std::string(report.status.message());
    if (report.error_column > 0) {
      e["column"] = report.error_column;
      e["expected"] = RelationsString(report.error_expected);
      e["observed"] = RelationsString(report.error_observed);
    }
    doc["error"] = e;
  }
  auto sec_json = [](const Sec& sec) {
    json rows = json::object();
    for (int r = 0; r < kPairCount; ++r) rows[RowName(r)] = sec.RowString(r);
    return rows;
  };
  doc["expected_sec"] = sec_json(report.expected_sec);
  doc["observed_sec"] = sec_json(report.ObservedSec());
  doc["columns"] = json::array();
  for (const auto& c : report.columns) {
    doc["columns"].push_back({{"column", c.column},
                              {"expected", RelationsString(c.expected)},
                              {"observed", RelationsString(c.observed)},
                              {"time", round_time(c.time)},
                              {"matched", c.matched}});
  }
  doc["events"] = json::array();
  for (const auto& e : report.events) {
    json j = {{"time", round_time(e.time)},
              {"state", std::string(FsmStateName(e.state))},
              {"column", e.column}};
    if (!e.primitive.empty()) j["primitive"] = e.primitive;
    if (!e.detail.empty()) j["detail"] = e.detail;
    doc["events"].push_back(std::move(j));
  }
  return doc.dump(2) + "\n";
}

}  // namespace roar::exec
