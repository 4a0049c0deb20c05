// Learning an action from a demonstration: SEC extraction, segmentation at the SEC's columns,
// one DMP per segment.
#include "roar/exec/learn.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"

namespace roar::exec {
namespace {

using json = nlohmann::json;

struct Sample {
  double time = 0;
  Vec3 position{};
  double gripper = 0;
};

// Fingers closing or opening by more than this between two samples count as a gripper event.
constexpr double kGripperChange = 0.002;
// Moves shorter than this are left out (nothing to learn).
constexpr double kMinMove = 0.003;
// Metres a motion that breaks a contact goes on beyond the demonstrated one.
constexpr double kOvershoot = 0.02;

std::string LineColumn(std::string_view text, size_t byte) {
  int line = 1, col = 1;
  for (size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return absl::StrCat(line, ":", col);
}

absl::Status Bad(const std::string& source, const std::string& where, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(source, ": ", where, ": ", what));
}

absl::StatusOr<Vec3> ReadVec3(const json& v, const std::string& source, const std::string& path) {
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
      !v[2].is_number()) {
    return Bad(source, path, "expected [x, y, z]");
  }
  return Vec3{v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double Norm(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

// The sample nearest to time t.
const Sample& At(const std::vector<Sample>& traj, double t) {
  auto it = std::lower_bound(traj.begin(), traj.end(), t,
                             [](const Sample& s, double x) { return s.time < x; });
  if (it == traj.end()) return traj.back();
  if (it != traj.begin() && t - (it - 1)->time < it->time - t) return *(it - 1);
  return *it;
}

// The segment [t0, t1] of the trajectory relative to its start: a DMP demonstration.
json SegmentDemo(const std::vector<Sample>& traj, double t0, double t1) {
  std::vector<Sample> seg;
  for (const auto& s : traj) {
    if (s.time >= t0 - 1e-9 && s.time <= t1 + 1e-9) seg.push_back(s);
  }
  const Vec3 p0 = At(traj, t0).position, p1 = At(traj, t1).position;
  if (seg.size() < 3) {  // too few samples: the straight line between the ends
    seg = {Sample{t0, p0, 0}, Sample{0.5 * (t0 + t1), {}, 0}, Sample{t1, p1, 0}};
    for (int k = 0; k < 3; ++k) seg[1].position[k] = 0.5 * (p0[k] + p1[k]);
  }
  size_t stride = std::max<size_t>(1, seg.size() / 80);
  json demo = json::array();
  double last = -1;
  for (size_t i = 0; i < seg.size(); i += stride) {
    double t = seg[i].time - seg.front().time;
    if (t <= last) continue;
    Vec3 d = Sub(seg[i].position, seg.front().position);
    demo.push_back({t, d[0], d[1], d[2]});
    last = t;
  }
  double t_end = seg.back().time - seg.front().time;
  if (t_end > last) {
    Vec3 d = Sub(seg.back().position, seg.front().position);
    demo.push_back({t_end, d[0], d[1], d[2]});
  }
  return demo;
}

}  // namespace

absl::StatusOr<LearnedAction> LearnAction(std::string_view demo_text, const std::string& source,
                                          double min_duration) {
  json doc;
  try {
    doc = json::parse(demo_text.begin(), demo_text.end());
  } catch (const json::parse_error& e) {
    return absl::InvalidArgumentError(
        absl::StrCat(source, ":", LineColumn(demo_text, e.byte), ": not JSON"));
  }
  if (!doc.is_object()) return Bad(source, "(document)", "expected an object");
  for (const char* key : {"action", "parameters", "roles", "relations", "trajectory"}) {
    if (!doc.contains(key)) return Bad(source, "(document)", absl::StrCat("missing \"", key, "\""));
  }
  if (!doc["action"].is_string() || doc["action"].get<std::string>().empty()) {
    return Bad(source, "action", "expected the new action's name");
  }
  const std::string name = doc["action"].get<std::string>();
  // Roles' origins at the start (where goals are anchored).
  std::array<Vec3, kRoleCount> origins{};
  std::array<bool, kRoleCount> has_origin{};
  if (doc.contains("objects")) {
    if (!doc["objects"].is_object()) return Bad(source, "objects", "expected role: [x, y, z]");
    for (const auto& [key, value] : doc["objects"].items()) {
      auto role = ParseRole(key);
      if (!role.ok()) return Bad(source, "objects." + key, std::string(role.status().message()));
      ROAR_ASSIGN_OR_RETURN(origins[static_cast<int>(*role)],
                            ReadVec3(value, source, "objects." + key));
      has_origin[static_cast<int>(*role)] = true;
    }
  }
  // The relation sequence.
  const json& rel = doc["relations"];
  if (!rel.is_array() || rel.empty()) {
    return Bad(source, "relations", "expected [{\"time\": T, \"relations\": \"NNNNTN\"}, ...]");
  }
  std::vector<ContactGraph> graphs;
  for (size_t i = 0; i < rel.size(); ++i) {
    std::string path = absl::StrCat("relations[", i, "]");
    const json& g = rel[i];
    if (!g.is_object() || !g.contains("time") || !g["time"].is_number() ||
        !g.contains("relations") || !g["relations"].is_string()) {
      return Bad(source, path, "expected {\"time\": T, \"relations\": \"NNNNTN\"}");
    }
    ContactGraph c;
    c.time = g["time"].get<double>();
    std::string r = g["relations"].get<std::string>();
    if (r.size() != kPairCount) {
      return Bad(source, path + ".relations",
                 absl::StrCat("expected ", kPairCount, " relations (N, T, A), got '", r, "'"));
    }
    for (int k = 0; k < kPairCount; ++k) {
      auto x = ParseRelation(r[k]);
      if (!x.ok() || *x == Relation::kAny) {
        return Bad(source, path + ".relations",
                   absl::StrCat("'", std::string(1, r[k]), "' at ", k + 1, " (", RowName(k),
                                ") is not N, T or A"));
      }
      c.relations[k] = *x;
    }
    if (!graphs.empty() && c.time <= graphs.back().time) {
      return Bad(source, path + ".time", "times must increase");
    }
    graphs.push_back(c);
  }
  // The manipulator's trajectory.
  const json& tr = doc["trajectory"];
  if (!tr.is_array() || tr.size() < 3) {
    return Bad(source, "trajectory", "expected at least 3 samples [t, x, y, z, gripper]");
  }
  std::vector<Sample> traj;
  for (size_t i = 0; i < tr.size(); ++i) {
    const json& s = tr[i];
    std::string path = absl::StrCat("trajectory[", i, "]");
    if (!s.is_array() || s.size() != 5 ||
        !std::all_of(s.begin(), s.end(), [](const json& v) { return v.is_number(); })) {
      return Bad(source, path, "expected [t, x, y, z, gripper]");
    }
    Sample x{s[0].get<double>(), {s[1].get<double>(), s[2].get<double>(), s[3].get<double>()},
             s[4].get<double>()};
    if (!traj.empty() && x.time <= traj.back().time) {
      return Bad(source, path, "times must increase");
    }
    traj.push_back(x);
  }

  // SEC extraction, and the time each column began (the same runs ExtractSec keeps).
  Sec sec = ExtractSec(graphs, min_duration);
  std::vector<double> times;
  {
    std::vector<Relations> cols;
    size_t i = 0;
    while (i < graphs.size()) {
      size_t j = i + 1;
      while (j < graphs.size() && graphs[j].relations == graphs[i].relations) ++j;
      double end = j < graphs.size() ? graphs[j].time : graphs.back().time;
      bool lasting = cols.empty() || j == graphs.size() || end - graphs[i].time >= min_duration;
      if (lasting && (cols.empty() || cols.back() != graphs[i].relations)) {
        cols.push_back(graphs[i].relations);
        times.push_back(graphs[i].time);
      }
      i = j;
    }
  }
  if (sec.columns() < 2) {
    return Bad(source, "relations",
               "the relations never change: a SEC needs at least two columns to learn from");
  }
  if (times.front() < traj.front().time - 1e-9 || times.back() > traj.back().time + 1e-9) {
    return Bad(source, "trajectory", "does not cover the relations' times");
  }
  times.front() = traj.front().time;

  // One transition per column change; the trajectory's segment between the two columns gives
  // its primitives.
  json demos = json::object();
  json transitions = json::array();
  int segment = 0;
  auto move = [&](double t0, double t1, const std::string& prim_name, const std::string& expect,
                  Role role, std::optional<Role> align) -> json {
    std::string demo_name = absl::StrCat("segment", ++segment);
    demos[demo_name] = SegmentDemo(traj, t0, t1);
    const double demo_duration = demos[demo_name].back()[0].get<double>();
    Vec3 end = At(traj, t1).position, start = At(traj, t0).position;
    Vec3 offset = role == Role::kManipulator ? Sub(end, start)
                                             : Sub(end, origins[static_cast<int>(role)]);
    json p = {{"name", prim_name},
              {"type", "move"},
              {"expect", expect},
              {"demo", demo_name},
              {"duration", std::max(0.2, demo_duration)},
              {"goal",
               {{"role", std::string(RoleName(role))},
                {"at", "origin"},
                {"offset", {offset[0], offset[1], offset[2]}}}}};
    if (align) p["align"] = std::string(RoleName(*align));
    return p;
  };
  auto displacement = [&](double t0, double t1) {
    return Norm(Sub(At(traj, t1).position, At(traj, t0).position));
  };
  for (int k = 0; k + 1 < sec.columns(); ++k) {
    const Relations& prev = sec.column(k);
    const Relations& next = sec.column(k + 1);
    double t0 = times[k], t1 = times[k + 1];
    json prims = json::array();
    constexpr int kMP = 0;  // manipulator-primary
    bool held = prev[kMP] == Relation::kTouching;
    if (prev[kMP] == Relation::kNotTouching && next[kMP] == Relation::kTouching) {
      // Reach the primary, then grasp it: the move ends where the fingers begin to close.
      double g0 = At(traj, t0).gripper, close = t1;
      for (const auto& s : traj) {
        if (s.time > t0 && s.time <= t1 && s.gripper < g0 - kGripperChange) {
          close = s.time;
          break;
        }
      }
      int r = static_cast<int>(Role::kPrimary);
      if (!has_origin[r]) return Bad(source, "objects", "the primary's origin is needed (grasp)");
      // The reach is cut where its final descent begins (the last point 3 cm above where it
      // ends), so that the object is approached from above wherever it lies.
      double descent = 0, end_z = At(traj, close).position[2];
      for (const auto& s : traj) {
        if (s.time > t0 && s.time < close && s.position[2] > end_z + 0.03) descent = s.time;
      }
      if (descent > t0 + 0.1 && close - descent > 0.1) {
        prims.push_back(move(t0, descent, "reach", "stay", Role::kPrimary, Role::kPrimary));
        prims.push_back(move(descent, close, "descend", "stay", Role::kPrimary, std::nullopt));
      } else {
        prims.push_back(move(t0, close, "reach", "stay", Role::kPrimary, Role::kPrimary));
      }
      prims.push_back({{"name", "grasp"}, {"type", "grasp"}, {"expect", "through"},
                       {"object", "primary"}});
    } else if (held && next[kMP] == Relation::kNotTouching) {
      // Let go: any motion before the fingers begin to open, then the release.
      double g0 = At(traj, t0).gripper, open = t1;
      for (const auto& s : traj) {
        if (s.time > t0 && s.time <= t1 && s.gripper > g0 + kGripperChange) {
          open = s.time;
          break;
        }
      }
      // The carried primary goes where it is let go relative to the destination (the
      // secondary), else relative to where the hand was.
      if (displacement(t0, open) > kMinMove) {
        bool to_secondary = has_origin[static_cast<int>(Role::kSecondary)];
        prims.push_back(move(t0, open, to_secondary ? "place" : "settle", "stay",
                             to_secondary ? Role::kSecondary : Role::kManipulator, std::nullopt));
      }
      prims.push_back({{"name", "release"}, {"type", "release"}, {"expect", "through"}});
    } else {
      // A motion that makes or breaks a contact: towards the object it reaches (a guarded
      // move), or away (a lift).
      int row = -1;
      for (int r = 0; r < kPairCount; ++r) {
        if (prev[r] != next[r]) {
          row = r;
          break;
        }
      }
      auto [a, b] = kRowRoles[row];
      bool moved_by_hand = a == Role::kManipulator || (a == Role::kPrimary && held);
      if (!moved_by_hand) {
        // Nothing the hand moves makes or breaks this contact (a released cup falling into a
        // bucket): wait for it.
        prims.push_back({{"name", "wait"}, {"type", "wait"}, {"expect", "until"},
                         {"duration", std::max(0.2, t1 - t0) + 0.5}});
      } else if (next[row] == Relation::kTouching) {
        Role target = b;
        if (!has_origin[static_cast<int>(target)]) {
          return Bad(source, "objects",
                     absl::StrCat("the ", std::string(RoleName(target)), "'s origin is needed (column ", k + 2,
                                  ")"));
        }
        prims.push_back(move(t0, t1, "reach " + std::string(RoleName(target)), "until", target,
                             std::nullopt));
      } else {
        // Breaking a contact: the demonstrated motion, carried on by kOvershoot so that the
        // contact breaks also from a slightly different start.
        json p = move(t0, t1, "withdraw", "through", Role::kManipulator, std::nullopt);
        Vec3 d = Sub(At(traj, t1).position, At(traj, t0).position);
        double n = Norm(d);
        if (n > 1e-6) {
          for (int k = 0; k < 3; ++k) p["goal"]["offset"][k] = d[k] * (n + kOvershoot) / n;
        }
        prims.push_back(p);
      }
    }
    transitions.push_back({{"to", k + 2}, {"primitives", prims}});
  }
  // The rest of the trajectory after the last column: a retreat that keeps it.
  if (displacement(times.back(), traj.back().time) > kMinMove) {
    transitions.back()["primitives"].push_back(
        move(times.back(), traj.back().time, "retract", "after", Role::kManipulator,
             std::nullopt));
  }
  json sec_rows = json::object();
  for (int r = 0; r < kPairCount; ++r) sec_rows[RowName(r)] = sec.RowString(r);
  json out = {{"action", name},
              {"comment", absl::StrCat("learned from the demonstration ", source, " (",
                                       sec.columns(), " SEC columns, ", segment, " DMPs)")},
              {"parameters", doc["parameters"]},
              {"roles", doc["roles"]},
              {"sec", sec_rows},
              {"demos", demos},
              {"transitions", transitions}};
  if (doc.contains("affordances")) out["affordances"] = doc["affordances"];
  LearnedAction learned;
  learned.json = out.dump(1);
  learned.column_times = times;
  auto parsed = ParseAction(learned.json, name + ".action.json");
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source, ": the learned action is not valid: ", parsed.status().message()));
  }
  learned.action = *std::move(parsed);
  return learned;
}

std::string DemonstrationJson(const ExecutionReport& report, const ActionDefinition& action,
                              const std::array<Vec3, kRoleCount>& start_origins,
                              const std::string& name, int stride) {
  json relations = json::array();
  for (size_t i = 0; i < report.graphs.size(); ++i) {
    if (i > 0 && report.graphs[i].relations == report.graphs[i - 1].relations) continue;
    relations.push_back({{"time", report.graphs[i].time},
                         {"relations", RelationsString(report.graphs[i].relations)}});
  }
  json trajectory = json::array();
  for (size_t i = 0; i < report.trajectory.size(); ++i) {
    if (i % std::max(1, stride) != 0 && i + 1 != report.trajectory.size()) continue;
    const auto& row = report.trajectory[i];
    trajectory.push_back({row.time, row.hand.position[0], row.hand.position[1],
                          row.hand.position[2], row.gripper});
  }
  json roles = json::object();
  json objects = json::object();
  for (int r = 0; r < kRoleCount; ++r) {
    const RoleBinding& b = action.roles[r];
    if (!b.bound()) continue;
    roles[std::string(RoleName(Role(r)))] =
        b.parameter >= 0 ? action.parameters[b.parameter] : "category:" + b.category;
    if (!report.roles[r].empty()) {
      objects[std::string(RoleName(Role(r)))] = {start_origins[r][0], start_origins[r][1],
                                                 start_origins[r][2]};
    }
  }
  json affordances = json::object();
  for (size_t i = 0; i < action.affordances.size() && i < action.parameters.size(); ++i) {
    if (!action.affordances[i]) continue;
    affordances[action.parameters[i]] = {{"action", action.affordances[i]->action},
                                         {"role", action.affordances[i]->role},
                                         {"predicate", action.affordances[i]->predicate}};
  }
  json doc = {{"action", name},
              {"comment", absl::StrCat("a demonstration recorded from ", report.call.ToString(),
                                       " on the simulated arm")},
              {"parameters", action.parameters},
              {"roles", roles},
              {"objects", objects},
              {"relations", relations},
              {"trajectory", trajectory}};
  if (!affordances.empty()) doc["affordances"] = affordances;
  return doc.dump(1) + "\n";
}

}  // namespace roar::exec
