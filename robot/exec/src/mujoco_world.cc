// MJCF generation for the simulated world: object bodies by category (segmented vegetables,
// dressing drops), cutting contact pairs, segment and grasp welds.
#include "mujoco_world.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <span>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embedded_files.h"
#include "roar/common/status.h"

namespace roar::exec {

namespace {

using nlohmann::json;

constexpr char kArmFile[] = "arm7.xml";
constexpr char kObjectsFile[] = "objects.json";

absl::StatusOr<std::string> ReadModelFile(const std::string& dir, const std::string& name) {
  if (dir.empty()) {
    for (const auto& f : embedded::files()) {
      if (f.name == name) return std::string(f.text);
    }
    return absl::NotFoundError(absl::StrCat("no built-in model file ", name));
  }
  std::string path = absl::StrCat(dir, "/", name);
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read model file '", path, "'"));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

std::string Nums(const json& a) {
  std::vector<std::string> parts;
  for (const auto& v : a) parts.push_back(Num(v.get<double>()));
  return absl::StrJoin(parts, " ");
}

Vec3 ReadVec3(const json& c, const char* key, Vec3 fallback) {
  auto it = c.find(key);
  if (it == c.end()) return fallback;
  return {(*it)[0].get<double>(), (*it)[1].get<double>(), (*it)[2].get<double>()};
}

bool ValidBodyName(const std::string& n) {
  for (char ch : n) {
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '_' && ch != '-' && ch != '.') {
      return false;
    }
  }
  return true;
}

// The category's entry with `like` resolved (at most a few levels deep).
absl::StatusOr<json> ResolveCategory(const json& categories, const std::string& name) {
  auto it = categories.find(name);
  if (it == categories.end()) return absl::NotFoundError(name);
  json c = *it;
  for (int depth = 0; c.contains("like") && depth < 8; ++depth) {
    std::string base_name = c["like"].get<std::string>();
    auto b = categories.find(base_name);
    if (b == categories.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("category '", name, "' is like unknown category '", base_name, "'"));
    }
    json merged = *b;
    c.erase("like");
    for (auto& [k, v] : c.items()) merged[k] = v;
    c = std::move(merged);
  }
  return c;
}

struct GeomText {
  std::string xml;
  bool blade = false;
  std::string name;
};

// Geom attributes a catalogue entry may set besides its shape: friction (1 to 3 numbers),
// contact dimensionality, priority (the higher-priority geom's friction and condim win) and
// solref (stiffness and damping of its contacts).
void AppendContactAttributes(const json& g, std::string* xml) {
  if (g.contains("friction")) absl::StrAppend(xml, " friction=\"", Nums(g["friction"]), "\"");
  if (g.contains("condim")) absl::StrAppend(xml, " condim=\"", g["condim"].get<int>(), "\"");
  if (g.contains("priority")) absl::StrAppend(xml, " priority=\"", g["priority"].get<int>(), "\"");
  if (g.contains("solref")) absl::StrAppend(xml, " solref=\"", Nums(g["solref"]), "\"");
}

// Collision filtering (contype/conaffinity; a pair collides when one's type meets the other's
// affinity): objects are of type 1, the arm of type 2 (arm7.xml), fixed objects and the floor of
// type 4 with no affinity of their own. Objects meet all three, the arm meets objects and fixed
// ones, fixed ones meet what moves. A geom with "meets_fixed": false (a container's wall or an
// extra square of its bottom, which another geom of the same body holds above the table) does
// not meet fixed ones: resting boxes make four contacts each, most of them redundant.
constexpr char kFixedCollision[] = " contype=\"4\" conaffinity=\"0\"";
constexpr char kAboveFixedCollision[] = " conaffinity=\"3\"";

// The geoms of a list as MJCF, each named `prefix_gN`; `mass` is shared among them. A "ring"
// expands into `count` boxes around the z axis, leaving out the indices in `skip` (an opening).
// The geoms of a `fixed` object collide as fixed ones.
absl::StatusOr<std::vector<GeomText>> Geoms(const json& list, const std::string& prefix,
                                            double mass, bool fixed) {
  std::vector<json> expanded;
  for (const auto& g : list) {
    if (g.value("type", "") != "ring") {
      expanded.push_back(g);
      continue;
    }
    int count = g.value("count", 12);
    double radius = g.at("radius").get<double>();
    Vec3 pos = ReadVec3(g, "pos", {0, 0, 0});
    std::vector<int> skip = g.value("skip", std::vector<int>{});
    for (int k = 0; k < count; ++k) {
      if (std::find(skip.begin(), skip.end(), k) != skip.end()) continue;
      double a = 2 * M_PI * k / count;
      json box = g;
      box.erase("skip");
      box["type"] = "box";
      box["pos"] = {pos[0] + radius * std::cos(a), pos[1] + radius * std::sin(a), pos[2]};
      box["euler"] = {0, 0, a * 180 / M_PI};
      expanded.push_back(box);
    }
  }
  std::vector<GeomText> out;
  double each = expanded.empty() ? 0 : mass / expanded.size();
  for (size_t i = 0; i < expanded.size(); ++i) {
    const json& g = expanded[i];
    GeomText t;
    t.name = absl::StrCat(prefix, "_g", i);
    t.blade = g.value("blade", false);
    std::string type = g.value("type", "box");
    t.xml = absl::StrCat("<geom name=\"", t.name, "\" class=\"object\" type=\"", type, "\" size=\"",
                         Nums(g.at("size")), "\"");
    if (g.contains("pos")) absl::StrAppend(&t.xml, " pos=\"", Nums(g["pos"]), "\"");
    if (g.contains("euler")) absl::StrAppend(&t.xml, " euler=\"", Nums(g["euler"]), "\"");
    if (g.contains("rgba")) absl::StrAppend(&t.xml, " rgba=\"", Nums(g["rgba"]), "\"");
    AppendContactAttributes(g, &t.xml);
    if (fixed) {
      t.xml += kFixedCollision;
    } else if (!g.value("meets_fixed", true)) {
      t.xml += kAboveFixedCollision;
    }
    if (each > 0) absl::StrAppend(&t.xml, " mass=\"", Num(each), "\"");
    t.xml += "/>";
    out.push_back(std::move(t));
  }
  return out;
}

// One MuJoCo body of a scene object: its name, pose (world) and geoms (body frame).
struct BodyText {
  std::string name;
  Vec3 pos{};
  std::array<double, 4> quat{1, 0, 0, 0};
  std::vector<GeomText> geoms;
};

// v turned by the unit quaternion q (w, x, y, z).
Vec3 Rotate(const std::array<double, 4>& q, const Vec3& v) {
  double w = q[0], x = q[1], y = q[2], z = q[3];
  // t = 2 (q_vec x v); v' = v + w t + q_vec x t
  Vec3 t = {2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])};
  return {v[0] + w * t[0] + (y * t[2] - z * t[1]), v[1] + w * t[1] + (z * t[0] - x * t[2]),
          v[2] + w * t[2] + (x * t[1] - y * t[0])};
}

// The bodies of a catalogue entry placed at `pose`:
// - "segments" {count, length, radius, ...}: `count` capsules in a row along the body's x axis,
//   1 mm apart, one body each (the root holds the first, offset so that the root's frame is
//   the middle of the row): a cuttable vegetable whose pieces come apart;
// - "particles" {count, radius, per_layer, ...}: spheres stacked in layers of 1, 2 or 4 above
//   the pose, one body each: the drops of a dressing;
// - otherwise one body with the entry's "geoms".
absl::StatusOr<std::vector<BodyText>> Bodies(const json& c, const std::string& root,
                                             const Pose& pose, double mass, bool fixed) {
  std::vector<BodyText> out;
  auto body_at = [&](const std::string& name, const Vec3& offset) {
    BodyText b;
    b.name = name;
    Vec3 r = Rotate(pose.orientation, offset);
    for (int k = 0; k < 3; ++k) b.pos[k] = pose.position[k] + r[k];
    b.quat = pose.orientation;
    return b;
  };
  if (c.contains("segments")) {
    const json& s = c["segments"];
    int count = s.value("count", 4);
    double length = s.at("length").get<double>(), radius = s.at("radius").get<double>();
    double piece = length / count, half = std::max(0.0, 0.5 * (piece - 0.001) - radius);
    json g = s;
    for (const char* k : {"count", "length", "radius"}) g.erase(k);
    g["type"] = "capsule";
    g["size"] = {radius, half};
    g["euler"] = {0, 90, 0};
    for (int i = 0; i < count; ++i) {
      double x = -0.5 * length + (i + 0.5) * piece;
      std::string name = i == 0 ? root : absl::StrCat(root, "_s", i);
      BodyText b = body_at(name, i == 0 ? Vec3{0, 0, 0} : Vec3{x, 0, 0});
      json gi = g;
      if (i == 0) gi["pos"] = {x, 0, 0};
      ROAR_ASSIGN_OR_RETURN(b.geoms, Geoms(json::array({gi}), name, mass / count, fixed));
      out.push_back(std::move(b));
    }
    return out;
  }
  if (c.contains("particles")) {
    const json& s = c["particles"];
    int count = s.value("count", 10), per_layer = s.value("per_layer", 4);
    double radius = s.at("radius").get<double>(), step = 2 * radius + 0.001;
    json g = s;
    for (const char* k : {"count", "radius", "per_layer"}) g.erase(k);
    g["type"] = "sphere";
    g["size"] = {radius};
    for (int i = 0; i < count; ++i) {
      int layer = i / per_layer, k = i % per_layer;
      Vec3 offset = {0, 0, layer * step};
      if (per_layer >= 2) offset[0] = (k % 2 - 0.5) * step;
      if (per_layer >= 4) offset[1] = (k / 2 - 0.5) * step;
      std::string name = i == 0 ? root : absl::StrCat(root, "_p", i);
      BodyText b = body_at(name, {0, 0, 0});
      // Layers are stacked along the world's vertical whatever the pose's orientation.
      for (int d = 0; d < 3; ++d) b.pos[d] = pose.position[d] + offset[d];
      if (i == 0) {
        b.pos = pose.position;
        g["pos"] = {offset[0], offset[1], offset[2]};
      } else {
        g.erase("pos");
      }
      ROAR_ASSIGN_OR_RETURN(b.geoms, Geoms(json::array({g}), name, mass / count, fixed));
      out.push_back(std::move(b));
    }
    return out;
  }
  BodyText b = body_at(root, {0, 0, 0});
  ROAR_ASSIGN_OR_RETURN(b.geoms, Geoms(c.at("geoms"), root, mass, fixed));
  out.push_back(std::move(b));
  return out;
}

absl::Status Replace(std::string* xml, const std::string& marker, const std::string& text) {
  size_t at = xml->find(marker);
  if (at == std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat("the arm model lacks the marker ", marker));
  }
  xml->replace(at, marker.size(), text);
  return absl::OkStatus();
}

}  // namespace

const std::string& WorldObject::body() const {
  static const std::string kNone;
  return bodies.empty() ? kNone : bodies.front();
}

absl::StatusOr<ModelFiles> LoadModelFiles(const std::string& dir) {
  ModelFiles files;
  ROAR_ASSIGN_OR_RETURN(files.arm_xml, ReadModelFile(dir, kArmFile));
  ROAR_ASSIGN_OR_RETURN(files.objects_json, ReadModelFile(dir, kObjectsFile));
  return files;
}

absl::StatusOr<World> BuildWorld(const Scene& scene, const ModelFiles& files) {
  json catalogue;
  try {
    catalogue = json::parse(files.objects_json);
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(kObjectsFile, ": ", e.what()));
  }
  const json& categories = catalogue.at("categories");
  World world;
  std::string bodies, contacts, welds;
  struct Cutting {
    std::string body;
    std::vector<GeomText> geoms;
  };
  std::vector<Cutting> cutters, cuttables;
  int manipulators = 0;
  for (const SceneObject& o : scene.objects) {
    std::string where = absl::StrCat("object '", o.name, "' (line ", o.line, ")");
    WorldObject w;
    w.name = o.name;
    w.category = o.category;
    if (o.category == "manipulator") {
      w.manipulator = true;
      world.base = o.pose;
      ++manipulators;
      world.objects.push_back(std::move(w));
      continue;
    }
    if (!ValidBodyName(o.name)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": a simulated object's name uses letters, digits, '_', '-', '.'"));
    }
    auto entry = ResolveCategory(categories, o.category);
    if (absl::IsNotFound(entry.status())) {
      std::vector<std::string> known = {"manipulator"};
      for (const auto& [k, v] : categories.items()) known.push_back(k);
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": no simulated body for category '", o.category,
                       "' (known: ", absl::StrJoin(known, ", "), ")"));
    }
    if (!entry.ok()) return entry.status();
    const json& c = *entry;
    try {
      std::string root = "o_" + o.name;
      w.fixed = c.value("fixed", false);
      w.graspable = c.value("graspable", false);
      w.cuts = c.value("cuts", false);
      // A scene attribute "blunt" of 1 or more: the blade passes through what it would cut but
      // parts nothing (fault injection: a knife that does not cut).
      auto blunt = o.attributes.find("blunt");
      w.blunt = w.cuts && blunt != o.attributes.end() && blunt->second >= 1;
      w.cuttable = c.value("cuttable", false);
      w.container = c.value("container", false);
      w.grasp = ReadVec3(c, "grasp", {0, 0, 0});
      w.axis_yaw = c.value("axis_yaw", 0.0) * M_PI / 180;
      w.tool_axis = ReadVec3(c, "tool_axis", {0, 0, -1});
      ROAR_ASSIGN_OR_RETURN(std::vector<BodyText> parts,
                            Bodies(c, root, o.pose, w.fixed ? 0.0 : c.value("mass", 0.2), w.fixed));
      for (const BodyText& b : parts) {
        const auto& p = b.pos;
        const auto& q = b.quat;
        absl::StrAppend(&bodies, "<body name=\"", b.name, "\" pos=\"", Num(p[0]), " ", Num(p[1]),
                        " ", Num(p[2]), "\" quat=\"", Num(q[0]), " ", Num(q[1]), " ", Num(q[2]),
                        " ", Num(q[3]), "\">");
        if (!w.fixed) absl::StrAppend(&bodies, "<freejoint name=\"", b.name, "\"/>");
        for (const auto& g : b.geoms) bodies += g.xml;
        bodies += "</body>\n";
        w.bodies.push_back(b.name);
        for (const auto& g : b.geoms) {
          if (w.cuts && g.blade) w.blade_geoms.push_back(g.name);
        }
        if (w.cuts) cutters.push_back({b.name, b.geoms});
        if (w.cuttable) cuttables.push_back({b.name, b.geoms});
      }
      // Consecutive segments are welded where they were built; a scene attribute "cut" of 1
      // or more starts them apart (a vegetable cut before the scene begins).
      auto cut = o.attributes.find("cut");
      bool precut = cut != o.attributes.end() && cut->second >= 1;
      if (c.contains("segments")) {
        for (size_t i = 1; i < w.bodies.size(); ++i) {
          std::string weld = absl::StrCat("segment_", o.name, "_", i);
          absl::StrAppend(&welds, "<weld name=\"", weld, "\" body1=\"", w.bodies[i - 1],
                          "\" body2=\"", w.bodies[i], "\" active=\"", precut ? "false" : "true",
                          "\" solref=\"0.004 1\"/>\n");
          w.segment_welds.push_back(weld);
        }
      }
      // The tool point defaults to the bottom centre of the body's geometry, which the arm
      // computes from the compiled model; mark it unset here with NaN.
      w.tool = ReadVec3(c, "tool", {NAN, NAN, NAN});
      if (w.graspable) {
        absl::StrAppend(&welds, "<weld name=\"grasp_", o.name, "\" body1=\"hand\" body2=\"", root,
                        "\" active=\"false\" solref=\"0.004 1\"/>\n");
      }
    } catch (const json::exception& e) {
      return absl::InvalidArgumentError(
          absl::StrCat(kObjectsFile, ": category '", o.category, "': ", e.what()));
    }
    world.objects.push_back(std::move(w));
  }
  if (manipulators != 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "a simulated scene needs exactly one object of category 'manipulator' (the arm), found ",
        manipulators));
  }
  // A cutter's blade passes through cuttable objects: its contacts with them are detected
  // (within 2 mm) but carry no force, because the gap is larger than any depth. The dynamic
  // pairs of the two bodies are excluded, so their other geoms get explicit ordinary pairs.
  for (const auto& cutter : cutters) {
    for (const auto& target : cuttables) {
      if (cutter.body == target.body) continue;
      absl::StrAppend(&contacts, "<exclude body1=\"", cutter.body, "\" body2=\"", target.body,
                      "\"/>\n");
      for (const auto& g : cutter.geoms) {
        for (const auto& h : target.geoms) {
          absl::StrAppend(&contacts, "<pair geom1=\"", g.name, "\" geom2=\"", h.name,
                          "\" condim=\"3\" margin=\"0.002\" gap=\"", g.blade ? "10" : "0.002",
                          "\"/>\n");
        }
      }
    }
  }
  world.xml = files.arm_xml;
  ROAR_RETURN_IF_ERROR(Replace(&world.xml, "<!-- @OBJECTS@ -->", bodies));
  ROAR_RETURN_IF_ERROR(Replace(&world.xml, "<!-- @CONTACT@ -->", contacts));
  ROAR_RETURN_IF_ERROR(Replace(&world.xml, "<!-- @EQUALITY@ -->", welds));
  return world;
}

}  // namespace roar::exec
