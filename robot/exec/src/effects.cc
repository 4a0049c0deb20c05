// Effects of executions measured from the world: parts inside containers, pieces, stirring.
#include "roar/exec/effects.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace roar::exec {

int PartsInside(const ObjectInfo& container, const ObjectInfo& contents) {
  double cx = 0.5 * (container.min[0] + container.max[0]);
  double cy = 0.5 * (container.min[1] + container.max[1]);
  double radius =
      0.5 * std::min(container.max[0] - container.min[0], container.max[1] - container.min[1]);
  int inside = 0;
  for (const Vec3& p : contents.parts) {
    bool within = std::hypot(p[0] - cx, p[1] - cy) < radius && p[2] >= container.min[2] &&
                  p[2] <= container.max[2] + 0.03;
    inside += within ? 1 : 0;
  }
  return inside;
}

std::vector<ObjectState> WorldState(const ArmBackend& arm) {
  std::vector<ObjectInfo> infos;
  for (const std::string& name : arm.objects()) {
    if (name == arm.manipulator()) continue;
    if (auto info = arm.Object(name); info.ok()) infos.push_back(*std::move(info));
  }
  std::vector<ObjectState> state;
  for (const ObjectInfo& container : infos) {
    ObjectState s;
    s.name = container.name;
    s.pieces = container.pieces;
    s.position = container.pose.position;
    for (const ObjectInfo& other : infos) {
      // No single body wider than a container is inside it (the bowl under a tilted bottle).
      bool wider = other.max[0] - other.min[0] > container.max[0] - container.min[0] ||
                   other.max[1] - other.min[1] > container.max[1] - container.min[1];
      if (!container.container || other.name == container.name ||
          (other.parts.size() == 1 && wider)) {
        continue;
      }
      if (int n = PartsInside(container, other); n > 0) s.contents.emplace_back(other.name, n);
    }
    state.push_back(std::move(s));
  }
  return state;
}

std::string DescribeWorld(const std::vector<ObjectState>& state) {
  std::vector<std::string> parts;
  for (const ObjectState& s : state) {
    if (s.pieces > 1) parts.push_back(absl::StrCat(s.name, ": ", s.pieces, " pieces"));
    if (!s.contents.empty()) {
      std::vector<std::string> held;
      for (const auto& [name, n] : s.contents) held.push_back(absl::StrCat(name, " ", n));
      parts.push_back(absl::StrCat(s.name, ": holds ", absl::StrJoin(held, ", ")));
    }
  }
  return absl::StrJoin(parts, "; ");
}

StirringMeasure MeasureStirring(const ExecutionReport& report, const std::string& primitive) {
  StirringMeasure m;
  std::vector<size_t> rows;
  for (size_t i = 0; i < report.trajectory.size(); ++i) {
    if (report.trajectory[i].primitive == primitive) rows.push_back(i);
  }
  if (rows.size() < 3) return m;
  double cx = 0, cy = 0;
  for (size_t i : rows) {
    cx += report.trajectory[i].tool[0];
    cy += report.trajectory[i].tool[1];
  }
  cx /= rows.size();
  cy /= rows.size();
  double swept = 0, previous = 0;
  m.touching_throughout = true;
  constexpr int kPrimarySecondary = 3;
  for (size_t k = 0; k < rows.size(); ++k) {
    const TrajectoryRow& r = report.trajectory[rows[k]];
    double dx = r.tool[0] - cx, dy = r.tool[1] - cy, angle = std::atan2(dy, dx);
    m.radius += std::hypot(dx, dy) / rows.size();
    if (k > 0) {
      double step = angle - previous;
      while (step > M_PI) step -= 2 * M_PI;
      while (step < -M_PI) step += 2 * M_PI;
      swept += step;
    }
    previous = angle;
    if (rows[k] < report.graphs.size() &&
        report.graphs[rows[k]].relations[kPrimarySecondary] != Relation::kTouching) {
      m.touching_throughout = false;
    } else if (rows[k] < report.graphs.size()) {
      m.touching_fraction += 1.0 / rows.size();
    }
  }
  m.revolutions = std::abs(swept) / (2 * M_PI);
  m.duration = report.trajectory[rows.back()].time - report.trajectory[rows.front()].time;
  if (m.revolutions >= 1) m.period = m.duration / m.revolutions;
  return m;
}

}  // namespace roar::exec
