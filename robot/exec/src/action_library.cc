// Action files (*.action.json): parsing, validation, the library, action calls, recognition.
#include "roar/exec/action_library.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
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

constexpr std::string_view kSuffix = ".action.json";

// Errors of one file, with the JSON path of the offending value.
class Reader {
 public:
  explicit Reader(const std::string& source) : source_(source) {}
  absl::Status Error(const std::string& path, const std::string& what) const {
    return absl::InvalidArgumentError(absl::StrCat(source_, ": ", path, ": ", what));
  }
  absl::StatusOr<const json*> Field(const json& obj, const std::string& path, const char* key,
                                    bool required = true) const {
    auto it = obj.find(key);
    if (it == obj.end()) {
      if (!required) return nullptr;
      return Error(path, absl::StrCat("missing \"", key, "\""));
    }
    return &*it;
  }
  absl::StatusOr<std::string> String(const json& obj, const std::string& path, const char* key,
                                     std::string fallback = "", bool required = true) const {
    ROAR_ASSIGN_OR_RETURN(const json* v, Field(obj, path, key, required));
    if (v == nullptr) return fallback;
    if (!v->is_string()) return Error(absl::StrCat(path, ".", key), "expected a string");
    return v->get<std::string>();
  }
  absl::StatusOr<double> Number(const json& obj, const std::string& path, const char* key,
                                double fallback) const {
    ROAR_ASSIGN_OR_RETURN(const json* v, Field(obj, path, key, false));
    if (v == nullptr) return fallback;
    if (!v->is_number()) return Error(absl::StrCat(path, ".", key), "expected a number");
    return v->get<double>();
  }
  // The value of `key` among `choices` (name, value); the error lists the names.
  template <typename T>
  absl::StatusOr<T> Choice(const json& obj, const std::string& path, const char* key,
                           const char* what,
                           const std::vector<std::pair<std::string, T>>& choices) const {
    ROAR_ASSIGN_OR_RETURN(std::string name, String(obj, path, key));
    std::vector<std::string> names;
    for (const auto& [n, value] : choices) {
      if (n == name) return value;
      names.push_back(n);
    }
    return Error(absl::StrCat(path, ".", key),
                 absl::StrCat("unknown ", what, " '", name, "' (expected ",
                              absl::StrJoin(names, ", "), ")"));
  }
  absl::StatusOr<Role> RoleField(const json& obj, const std::string& path, const char* key,
                                 Role fallback) const {
    ROAR_ASSIGN_OR_RETURN(std::string name, String(obj, path, key, "", false));
    if (name.empty()) return fallback;
    if (name == "hand") return Role::kManipulator;
    auto role = ParseRole(name);
    if (!role.ok())
      return Error(absl::StrCat(path, ".", key), std::string(role.status().message()));
    return *role;
  }

 private:
  const std::string& source_;
};

absl::StatusOr<std::vector<TrajectorySample>> ReadDemo(const Reader& r, const json& v,
                                                       const std::string& path) {
  if (!v.is_array()) return r.Error(path, "expected an array of [t, x, y, z] samples");
  std::vector<TrajectorySample> demo;
  for (size_t i = 0; i < v.size(); ++i) {
    const json& s = v[i];
    if (!s.is_array() || s.size() != 4 || !s[0].is_number() || !s[1].is_number() ||
        !s[2].is_number() || !s[3].is_number()) {
      return r.Error(absl::StrCat(path, "[", i, "]"), "expected [t, x, y, z]");
    }
    demo.push_back(
        {s[0].get<double>(), {s[1].get<double>(), s[2].get<double>(), s[3].get<double>()}});
  }
  return demo;
}

absl::StatusOr<GoalSpec> ReadGoal(const Reader& r, const json& g, const std::string& path) {
  if (!g.is_object()) return r.Error(path, "expected an object");
  GoalSpec goal;
  ROAR_ASSIGN_OR_RETURN(goal.role, r.RoleField(g, path, "role", Role::kManipulator));
  ROAR_ASSIGN_OR_RETURN(goal.at, r.String(g, path, "at", "origin", false));
  static const std::vector<std::string> kAnchors = {
      "grasp", "top",    "bottom",        "center",       "tool",
      "rim",   "origin", "initial_grasp", "initial_tool", "initial_origin"};
  if (std::find(kAnchors.begin(), kAnchors.end(), goal.at) == kAnchors.end()) {
    return r.Error(path + ".at", absl::StrCat("unknown anchor '", goal.at, "' (expected ",
                                              absl::StrJoin(kAnchors, ", "), ")"));
  }
  ROAR_ASSIGN_OR_RETURN(const json* offset, r.Field(g, path, "offset", false));
  if (offset != nullptr) {
    if (!offset->is_array() || offset->size() != 3) {
      return r.Error(path + ".offset", "expected [x, y, z]");
    }
    for (int k = 0; k < 3; ++k) {
      if (!(*offset)[k].is_number()) return r.Error(path + ".offset", "expected [x, y, z]");
      goal.offset[k] = (*offset)[k].get<double>();
    }
  }
  ROAR_ASSIGN_OR_RETURN(goal.along, r.Number(g, path, "along", 0.0));
  ROAR_ASSIGN_OR_RETURN(goal.toward, r.Number(g, path, "toward", 0.0));
  goal.keep_xy = g.value("keep_xy", false);
  goal.carried = g.value("carried", false);
  return goal;
}

absl::StatusOr<Primitive> ReadPrimitive(const Reader& r, const json& p, const std::string& path,
                                        const std::map<std::string, Dmp>& demos) {
  if (!p.is_object()) return r.Error(path, "expected an object");
  Primitive prim;
  ROAR_ASSIGN_OR_RETURN(prim.name, r.String(p, path, "name"));
  static const std::vector<std::pair<std::string, PrimitiveType>> kTypes = {
      {"move", PrimitiveType::kMove},
      {"grasp", PrimitiveType::kGrasp},
      {"release", PrimitiveType::kRelease},
      {"close", PrimitiveType::kClose},
      {"wait", PrimitiveType::kWait}};
  static const std::vector<std::pair<std::string, Expect>> kExpects = {
      {"stay", Expect::kStay},
      {"until", Expect::kUntil},
      {"through", Expect::kThrough},
      {"after", Expect::kAfter}};
  ROAR_ASSIGN_OR_RETURN(prim.type, r.Choice(p, path, "type", "primitive type", kTypes));
  ROAR_ASSIGN_OR_RETURN(prim.expect, r.Choice(p, path, "expect", "expectation", kExpects));
  ROAR_ASSIGN_OR_RETURN(prim.duration, r.Number(p, path, "duration", 1.0));
  if (!(prim.duration > 0) || prim.duration > 60) {
    return r.Error(path + ".duration", "expected seconds in (0, 60]");
  }
  ROAR_ASSIGN_OR_RETURN(prim.object, r.RoleField(p, path, "object", Role::kPrimary));
  ROAR_ASSIGN_OR_RETURN(prim.hold, r.Number(p, path, "hold", 0.0));
  if (prim.hold < 0 || prim.hold > 10) {
    return r.Error(path + ".hold", "expected seconds in [0, 10]");
  }
  prim.transient = p.value("transient", false);
  if (p.contains("parts")) {
    ROAR_ASSIGN_OR_RETURN(Role parts, r.RoleField(p, path, "parts", Role::kSecondary));
    if (parts == Role::kManipulator ||
        (prim.expect != Expect::kUntil && prim.expect != Expect::kThrough)) {
      return r.Error(path + ".parts",
                     "expected the role an until or through primitive parts (primary, secondary "
                     "or support)");
    }
    prim.parts = parts;
  }
  ROAR_ASSIGN_OR_RETURN(prim.debounce, r.Number(p, path, "debounce", 0.0));
  if (prim.debounce < 0 || prim.debounce > 1) {
    return r.Error(path + ".debounce", "expected seconds in [0, 1]");
  }
  if (prim.type == PrimitiveType::kMove) {
    ROAR_ASSIGN_OR_RETURN(const json* goal, r.Field(p, path, "goal"));
    ROAR_ASSIGN_OR_RETURN(prim.goal, ReadGoal(r, *goal, path + ".goal"));
    ROAR_ASSIGN_OR_RETURN(prim.demo, r.String(p, path, "demo"));
    auto d = demos.find(prim.demo);
    if (d == demos.end()) {
      return r.Error(path + ".demo",
                     absl::StrCat("no demonstration '", prim.demo, "' in \"demos\""));
    }
    prim.dmp = d->second;
    if (p.contains("align")) {
      ROAR_ASSIGN_OR_RETURN(Role align, r.RoleField(p, path, "align", Role::kPrimary));
      prim.align_to = align;
    }
    if (p.contains("tilt")) {
      const json& t = p["tilt"];
      std::string tpath = path + ".tilt";
      if (!t.is_object()) {
        return r.Error(tpath,
                       "expected {\"axis\": \"x|y|z\", \"degrees\": D} or {\"tool\": \"down\"}");
      }
      Tilt tilt;
      if (t.contains("tool")) {
        if (t["tool"] != "down") return r.Error(tpath + ".tool", "expected \"down\"");
        tilt.tool_down = true;
      } else {
        static const std::vector<std::pair<std::string, int>> kAxes = {
            {"x", 0}, {"y", 1}, {"z", 2}};
        ROAR_ASSIGN_OR_RETURN(tilt.axis, r.Choice(t, tpath, "axis", "axis", kAxes));
        ROAR_ASSIGN_OR_RETURN(double degrees, r.Number(t, tpath, "degrees", 0.0));
        if (std::abs(degrees) > 180) return r.Error(tpath + ".degrees", "expected [-180, 180]");
        tilt.angle = degrees * M_PI / 180;
      }
      prim.tilt = tilt;
    }
  }
  return prim;
}

// Checks the order of expectations within a transition: stay* (until | through) after*.
absl::Status CheckTransition(const Reader& r, const std::vector<Primitive>& prims,
                             const std::string& path) {
  int phase = 0, changes = 0;
  for (const Primitive& p : prims) {
    int want = p.expect == Expect::kStay ? 0 : p.expect == Expect::kAfter ? 2 : 1;
    if (want < phase || (want == 1 && changes > 0)) {
      return r.Error(path,
                     "primitives must be: any 'stay', then one 'until' or 'through', then "
                     "any 'after'");
    }
    if (want == 1) ++changes;
    phase = want;
  }
  if (changes != 1) {
    return r.Error(path, "exactly one primitive ('until' or 'through') must change the relations");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ActionDefinition> ParseAction(std::string_view text, const std::string& source) {
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    int line = 1, col = 1;
    for (size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    // Keep what follows nlohmann's "[json.exception...] parse error at line L, column C: ".
    if (auto colon = what.find(": ", what.find("parse error")); colon != std::string::npos) {
      what = what.substr(colon + 2);
    }
    return absl::InvalidArgumentError(
        absl::StrCat(source, ":", line, ":", col, ": invalid JSON: ", what));
  }
  Reader r(source);
  if (!doc.is_object()) return r.Error("(document)", "an action file is a JSON object");
  ActionDefinition a;
  a.source = source;
  ROAR_ASSIGN_OR_RETURN(a.name, r.String(doc, "(document)", "action"));
  ROAR_ASSIGN_OR_RETURN(const json* params, r.Field(doc, "(document)", "parameters"));
  if (!params->is_array()) return r.Error("parameters", "expected an array of names");
  for (const auto& p : *params) {
    if (!p.is_string()) return r.Error("parameters", "expected an array of names");
    a.parameters.push_back(p.get<std::string>());
  }
  // What the action relies on each parameter's object for: {"PARAM": {"action", "role",
  // "predicate"}}.
  a.affordances.resize(a.parameters.size());
  ROAR_ASSIGN_OR_RETURN(const json* cells, r.Field(doc, "(document)", "affordances", false));
  if (cells != nullptr) {
    if (!cells->is_object()) return r.Error("affordances", "expected an object");
    for (const auto& [key, value] : cells->items()) {
      std::string path = "affordances." + key;
      auto it = std::find(a.parameters.begin(), a.parameters.end(), key);
      if (it == a.parameters.end()) {
        return r.Error(path, absl::StrCat("'", key, "' is not a parameter (",
                                          absl::StrJoin(a.parameters, ", "), ")"));
      }
      if (!value.is_object())
        return r.Error(path, "expected {\"action\", \"role\", \"predicate\"}");
      AffordanceCell cell;
      ROAR_ASSIGN_OR_RETURN(cell.action, r.String(value, path, "action"));
      ROAR_ASSIGN_OR_RETURN(cell.role, r.String(value, path, "role"));
      ROAR_ASSIGN_OR_RETURN(cell.predicate, r.String(value, path, "predicate", "", false));
      a.affordances[it - a.parameters.begin()] = std::move(cell);
    }
  }
  // Roles: a parameter name, or "category:NAME".
  ROAR_ASSIGN_OR_RETURN(const json* roles, r.Field(doc, "(document)", "roles"));
  if (!roles->is_object()) return r.Error("roles", "expected an object");
  for (const auto& [key, value] : roles->items()) {
    auto role = ParseRole(key);
    if (!role.ok()) return r.Error("roles." + key, std::string(role.status().message()));
    if (!value.is_string()) return r.Error("roles." + key, "expected a parameter or category:NAME");
    std::string v = value.get<std::string>();
    RoleBinding& b = a.roles[static_cast<int>(*role)];
    if (v.rfind("category:", 0) == 0) {
      b.category = v.substr(9);
    } else {
      auto it = std::find(a.parameters.begin(), a.parameters.end(), v);
      if (it == a.parameters.end()) {
        return r.Error("roles." + key, absl::StrCat("'", v, "' is not a parameter (",
                                                    absl::StrJoin(a.parameters, ", "), ")"));
      }
      b.parameter = static_cast<int>(it - a.parameters.begin());
    }
  }
  if (doc.contains("contents")) {
    ROAR_ASSIGN_OR_RETURN(Role c, r.RoleField(doc, "(document)", "contents", Role::kSecondary));
    if (c == Role::kManipulator || c == Role::kPrimary) {
      return r.Error("contents", "expected the secondary or the support (a container)");
    }
    a.contents_role = c;
  }
  // The SEC, row by row.
  ROAR_ASSIGN_OR_RETURN(const json* sec, r.Field(doc, "(document)", "sec"));
  if (!sec->is_object()) return r.Error("sec", "expected an object of six rows");
  std::array<std::string, kPairCount> rows;
  for (const auto& [key, value] : sec->items()) {
    auto row = ParseRowName(key);
    if (!row.ok()) return r.Error("sec." + key, std::string(row.status().message()));
    if (!value.is_string()) return r.Error("sec." + key, "expected a string of N, T, A, *");
    rows[*row] = value.get<std::string>();
  }
  for (int k = 0; k < kPairCount; ++k) {
    if (rows[k].empty()) return r.Error("sec", absl::StrCat("missing row ", RowName(k)));
  }
  auto parsed = Sec::FromRows(rows);
  if (!parsed.ok()) return r.Error("sec", std::string(parsed.status().message()));
  a.sec = *std::move(parsed);
  // Demonstrations shared by the primitives, each fitted once.
  std::map<std::string, Dmp> demos;
  ROAR_ASSIGN_OR_RETURN(const json* demo_obj, r.Field(doc, "(document)", "demos", false));
  if (demo_obj != nullptr) {
    if (!demo_obj->is_object()) return r.Error("demos", "expected an object of demonstrations");
    for (const auto& [key, value] : demo_obj->items()) {
      ROAR_ASSIGN_OR_RETURN(std::vector<TrajectorySample> demo, ReadDemo(r, value, "demos." + key));
      auto dmp = Dmp::Fit(demo);
      if (!dmp.ok()) return r.Error("demos." + key, std::string(dmp.status().message()));
      demos.emplace(key, *std::move(dmp));
    }
  }
  ROAR_ASSIGN_OR_RETURN(const json* transitions, r.Field(doc, "(document)", "transitions"));
  if (!transitions->is_array() || static_cast<int>(transitions->size()) != a.sec.columns() - 1) {
    return r.Error("transitions", absl::StrCat("expected one transition per SEC column after the "
                                               "first (",
                                               a.sec.columns() - 1, ")"));
  }
  for (size_t k = 0; k < transitions->size(); ++k) {
    std::string path = absl::StrCat("transitions[", k, "]");
    const json& t = (*transitions)[k];
    if (!t.is_object()) return r.Error(path, "expected an object");
    if (t.contains("to") && (!t["to"].is_number_integer() || t["to"].get<int>() != int(k) + 2)) {
      return r.Error(path + ".to",
                     absl::StrCat("transitions are in column order; expected ", k + 2));
    }
    ROAR_ASSIGN_OR_RETURN(const json* prims, r.Field(t, path, "primitives"));
    if (!prims->is_array()) return r.Error(path + ".primitives", "expected an array");
    std::vector<Primitive> list;
    for (size_t i = 0; i < prims->size(); ++i) {
      ROAR_ASSIGN_OR_RETURN(
          Primitive p,
          ReadPrimitive(r, (*prims)[i], absl::StrCat(path, ".primitives[", i, "]"), demos));
      list.push_back(std::move(p));
    }
    ROAR_RETURN_IF_ERROR(CheckTransition(r, list, path));
    a.transitions.push_back(std::move(list));
  }
  return a;
}

absl::StatusOr<ActionLibrary> ActionLibrary::Load(const std::string& dir) {
  ActionLibrary lib;
  if (dir.empty()) {
    for (const auto& f : embedded::files()) {
      if (!f.name.ends_with(kSuffix)) continue;
      ROAR_ASSIGN_OR_RETURN(ActionDefinition a, ParseAction(f.text, std::string(f.name)));
      ROAR_RETURN_IF_ERROR(lib.Add(std::move(a)));
    }
    return lib;
  }
  std::error_code ec;
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    std::string name = entry.path().filename().string();
    if (name.size() > kSuffix.size() && name.ends_with(kSuffix)) files.push_back(entry.path());
  }
  if (ec)
    return absl::NotFoundError(
        absl::StrCat("cannot read action library '", dir, "': ", ec.message()));
  std::sort(files.begin(), files.end());
  for (const auto& path : files) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    ROAR_ASSIGN_OR_RETURN(ActionDefinition a, ParseAction(s.str(), path.string()));
    ROAR_RETURN_IF_ERROR(lib.Add(std::move(a)));
  }
  if (lib.actions_.empty()) {
    return absl::NotFoundError(absl::StrCat("no *.action.json files in '", dir, "'"));
  }
  return lib;
}

absl::Status ActionLibrary::Add(ActionDefinition action) {
  std::string name = action.name;
  if (auto it = actions_.find(name); it != actions_.end()) {
    return absl::AlreadyExistsError(absl::StrCat("action '", name, "' is defined in ",
                                                 it->second.source, " and ", action.source));
  }
  actions_.emplace(std::move(name), std::move(action));
  return absl::OkStatus();
}

const ActionDefinition* ActionLibrary::Find(std::string_view name) const {
  auto it = actions_.find(name);
  return it == actions_.end() ? nullptr : &it->second;
}

std::vector<const ActionDefinition*> ActionLibrary::actions() const {
  std::vector<const ActionDefinition*> out;
  for (const auto& [name, a] : actions_) out.push_back(&a);
  return out;
}

std::string ActionLibraryDirFromEnv() {
  const char* dir = std::getenv("ROAR_ACTION_LIBRARY_DIR");
  return dir == nullptr ? "" : dir;
}

std::string ActionCall::ToString() const {
  return absl::StrCat(name, "(", absl::StrJoin(arguments, ","), ")");
}

absl::StatusOr<ActionCall> ParseActionCall(std::string_view text) {
  auto trim = [](std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
  };
  std::string_view t = trim(text);
  size_t open = t.find('(');
  auto bad = [&](const std::string& what) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", std::string(text), "': ", what, " (expected name(arg,arg,...))"));
  };
  if (open == std::string_view::npos || t.back() != ')') return bad("no argument list");
  ActionCall call;
  call.name = std::string(trim(t.substr(0, open)));
  if (call.name.empty()) return bad("no action name");
  std::string_view args = t.substr(open + 1, t.size() - open - 2);
  if (!trim(args).empty()) {
    size_t start = 0;
    while (true) {
      size_t comma = args.find(',', start);
      std::string_view a = trim(args.substr(
          start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
      if (a.empty()) return bad("an empty argument");
      if (a.find_first_of("() \t") != std::string_view::npos)
        return bad(absl::StrCat("bad argument '", std::string(a), "'"));
      call.arguments.emplace_back(a);
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
  }
  return call;
}

absl::StatusOr<Recognition> Recognize(const Sec& observed, const ActionLibrary& library) {
  Recognition rec;
  SecSimilarity best;
  best.total = -1;
  for (const ActionDefinition* a : library.actions()) {
    SecSimilarity s = CompareSecs(observed, a->sec);
    rec.scores.emplace_back(a->name, s);
    // Ties (chains equal up to renaming roles) go to the action whose roles match as labelled.
    constexpr double kTie = 1e-9;
    if (s.total > best.total + kTie ||
        (s.total > best.total - kTie && s.aligned > best.aligned + kTie)) {
      best = s;
      rec.action = a->name;
      rec.similarity = s;
    }
  }
  if (rec.scores.empty()) return absl::NotFoundError("the action library is empty");
  return rec;
}

}  // namespace roar::exec
