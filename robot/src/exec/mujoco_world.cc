// MJCF generation for the simulated world: object bodies by category, cutting contact pairs,
// grasp welds.
#include "mujoco_world.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <span>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embedded_files.h"
#include "roar/common/status.h"

namespace roar::robot::exec {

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

// The geoms of a catalogue entry as MJCF, each named `prefix_gN`.
absl::StatusOr<std::vector<GeomText>> Geoms(const json& c, const std::string& prefix, double mass) {
  std::vector<json> expanded;
  for (const auto& g : c.at("geoms")) {
    if (g.value("type", "") != "ring") {
      expanded.push_back(g);
      continue;
    }
    int count = g.value("count", 12);
    double radius = g.at("radius").get<double>();
    Vec3 pos = ReadVec3(g, "pos", {0, 0, 0});
    for (int k = 0; k < count; ++k) {
      double a = 2 * M_PI * k / count;
      json box = g;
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
    if (each > 0) absl::StrAppend(&t.xml, " mass=\"", Num(each), "\"");
    t.xml += "/>";
    out.push_back(std::move(t));
  }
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
      w.body = "o_" + o.name;
      w.fixed = c.value("fixed", false);
      w.graspable = c.value("graspable", false);
      w.cuts = c.value("cuts", false);
      w.cuttable = c.value("cuttable", false);
      w.grasp = ReadVec3(c, "grasp", {0, 0, 0});
      w.axis_yaw = c.value("axis_yaw", 0.0) * M_PI / 180;
      ROAR_ASSIGN_OR_RETURN(std::vector<GeomText> geoms,
                            Geoms(c, w.body, w.fixed ? 0.0 : c.value("mass", 0.2)));
      const auto& p = o.pose.position;
      const auto& q = o.pose.orientation;
      absl::StrAppend(&bodies, "<body name=\"", w.body, "\" pos=\"", Num(p[0]), " ", Num(p[1]), " ",
                      Num(p[2]), "\" quat=\"", Num(q[0]), " ", Num(q[1]), " ", Num(q[2]), " ",
                      Num(q[3]), "\">");
      if (!w.fixed) absl::StrAppend(&bodies, "<freejoint name=\"", w.body, "\"/>");
      for (const auto& g : geoms) bodies += g.xml;
      bodies += "</body>\n";
      // The tool point defaults to the bottom centre of the body's geometry, which the arm
      // computes from the compiled model; mark it unset here with NaN.
      w.tool = ReadVec3(c, "tool", {NAN, NAN, NAN});
      if (w.cuts) cutters.push_back({w.body, geoms});
      if (w.cuttable) cuttables.push_back({w.body, geoms});
      if (w.graspable) {
        absl::StrAppend(&welds, "<weld name=\"grasp_", o.name, "\" body1=\"hand\" body2=\"", w.body,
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

}  // namespace roar::robot::exec
