// Scene files: JSON parsing (nlohmann/json), validation with line numbers.
#include "roar/exec/scene.h"

#include <cmath>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "absl/strings/str_cat.h"

namespace roar::exec {
namespace {

using nlohmann::json;

// A char iterator that reports how far the parser has read, so that SAX
// events can be given the line they were found on.
class CountingIterator {
 public:
  using iterator_category = std::forward_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  CountingIterator() = default;
  CountingIterator(const char* p, const char* base, size_t* pos) : p_(p), base_(base), pos_(pos) {}
  reference operator*() const { return *p_; }
  CountingIterator& operator++() {
    ++p_;
    if (pos_ != nullptr) *pos_ = static_cast<size_t>(p_ - base_);
    return *this;
  }
  CountingIterator operator++(int) {
    CountingIterator old = *this;
    ++*this;
    return old;
  }
  bool operator==(const CountingIterator& o) const { return p_ == o.p_; }
  bool operator!=(const CountingIterator& o) const { return p_ != o.p_; }

 private:
  const char* p_ = nullptr;
  const char* base_ = nullptr;
  size_t* pos_ = nullptr;
};

// Records, for every value, the byte offset where the parser met it, keyed by
// its path ("objects[2].pose.position").
class PathRecorder : public nlohmann::json_sax<json> {
 public:
  explicit PathRecorder(const size_t* pos) : pos_(pos) {}
  std::map<std::string, size_t> offsets;

  bool null() override { return Value(); }
  bool boolean(bool) override { return Value(); }
  bool number_integer(number_integer_t) override { return Value(); }
  bool number_unsigned(number_unsigned_t) override { return Value(); }
  bool number_float(number_float_t, const string_t&) override { return Value(); }
  bool string(string_t&) override { return Value(); }
  bool binary(binary_t&) override { return Value(); }
  bool start_object(std::size_t) override {
    Value();
    stack_.push_back(Frame{false, 0, 0, ""});
    return true;
  }
  bool key(string_t& k) override {
    stack_.back().key = k;
    return true;
  }
  bool end_object() override {
    stack_.pop_back();
    return true;
  }
  bool start_array(std::size_t) override {
    Value();
    stack_.push_back(Frame{true, 0, 0, ""});
    return true;
  }
  bool end_array() override {
    stack_.pop_back();
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    return false;
  }

 private:
  struct Frame {
    bool array;
    size_t next;      // arrays: index of the next element
    size_t current;   // arrays: index of the element being read
    std::string key;  // objects: the current key
  };
  std::string Path() const {
    std::string p;
    for (const auto& f : stack_) {
      if (f.array) {
        p += "[" + std::to_string(f.current) + "]";
      } else {
        if (!p.empty()) p += ".";
        p += f.key;
      }
    }
    return p;
  }
  bool Value() {
    if (!stack_.empty() && stack_.back().array) stack_.back().current = stack_.back().next++;
    offsets.emplace(Path(), *pos_);
    return true;
  }
  const size_t* pos_;
  std::vector<Frame> stack_;
};

struct LineCol {
  int line;
  int col;
};

LineCol LineColAt(std::string_view text, size_t offset) {
  LineCol lc{1, 1};
  for (size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++lc.line;
      lc.col = 1;
    } else {
      ++lc.col;
    }
  }
  return lc;
}

// Validates the parsed document, naming the line of the offending value.
class Checker {
 public:
  Checker(std::string_view text, const std::string& source, std::map<std::string, size_t> offsets)
      : text_(text), source_(source), offsets_(std::move(offsets)) {}

  absl::Status Error(const std::string& path, const std::string& what) const {
    // The value's own position, or that of its nearest enclosing value.
    std::string p = path;
    size_t offset = 0;
    while (true) {
      if (auto it = offsets_.find(p); it != offsets_.end()) {
        offset = it->second;
        break;
      }
      size_t cut = p.find_last_of(".[");
      if (cut == std::string::npos) break;
      p = p.substr(0, cut);
    }
    // The recorded offset is just past the value's first character; step back
    // to it so that the line is the value's own.
    LineCol lc = LineColAt(text_, offset > 0 ? offset - 1 : 0);
    return absl::InvalidArgumentError(absl::StrCat(source_, ":", lc.line, ":", lc.col, ": ",
                                                   path.empty() ? "" : path + ": ", what));
  }
  int LineOf(const std::string& path) const {
    auto it = offsets_.find(path);
    return it == offsets_.end() ? 0 : LineColAt(text_, it->second > 0 ? it->second - 1 : 0).line;
  }

 private:
  std::string_view text_;
  const std::string& source_;
  std::map<std::string, size_t> offsets_;
};

absl::Status ReadNumbers(const Checker& c, const json& v, const std::string& path, size_t n,
                         double* out) {
  if (!v.is_array() || v.size() != n) {
    return c.Error(path, absl::StrCat("expected an array of ", n, " numbers"));
  }
  for (size_t i = 0; i < n; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
      return c.Error(absl::StrCat(path, "[", i, "]"), "expected a finite number");
    }
    out[i] = v[i].get<double>();
  }
  return absl::OkStatus();
}

absl::Status ReadName(const Checker& c, const json& obj, const std::string& path, const char* field,
                      std::string* out) {
  auto it = obj.find(field);
  if (it == obj.end()) return c.Error(path, absl::StrCat("missing \"", field, "\""));
  std::string fpath = path + "." + field;
  if (!it->is_string()) return c.Error(fpath, "expected a string");
  std::string s = it->get<std::string>();
  if (s.empty() || s.size() > 200 || s.find_first_of(" \t\n\r(),") != std::string::npos) {
    return c.Error(fpath, absl::StrCat("'", s,
                                       "' is not a valid name (1-200 characters, no blanks, "
                                       "parentheses or commas)"));
  }
  *out = std::move(s);
  return absl::OkStatus();
}

}  // namespace

const SceneObject* Scene::Find(std::string_view name) const {
  for (const auto& o : objects) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

std::vector<std::string> Scene::Names() const {
  std::vector<std::string> names;
  names.reserve(objects.size());
  for (const auto& o : objects) names.push_back(o.name);
  return names;
}

absl::StatusOr<Scene> ParseScene(std::string_view text, const std::string& source) {
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    LineCol lc = LineColAt(text, e.byte > 0 ? e.byte - 1 : 0);
    std::string what = e.what();
    // nlohmann's message starts "[json.exception.parse_error.101] parse error at
    // line L, column C: "; keep the part after it.
    if (auto colon = what.find(": ", what.find("parse error")); colon != std::string::npos) {
      what = what.substr(colon + 2);
    }
    return absl::InvalidArgumentError(
        absl::StrCat(source, ":", lc.line, ":", lc.col, ": invalid JSON: ", what));
  } catch (const json::exception& e) {
    // E.g. out_of_range.406, a number too large for a double (found by
    // tests/fuzz/scene_fuzz; its input is in tests/fuzz/regressions).
    std::string what = e.what();
    if (auto bracket = what.find("] "); bracket != std::string::npos) what = what.substr(bracket + 2);
    return absl::InvalidArgumentError(absl::StrCat(source, ": invalid JSON: ", what));
  }
  size_t pos = 0;
  PathRecorder recorder(&pos);
  json::sax_parse(CountingIterator(text.data(), text.data(), &pos),
                  CountingIterator(text.data() + text.size(), text.data(), &pos), &recorder);
  Checker c(text, source, std::move(recorder.offsets));

  if (!doc.is_object()) return c.Error("", "a scene is a JSON object with an \"objects\" array");
  Scene scene;
  if (auto it = doc.find("name"); it != doc.end()) {
    if (!it->is_string()) return c.Error("name", "expected a string");
    scene.name = it->get<std::string>();
  }
  for (const auto& [key, value] : doc.items()) {
    if (key != "name" && key != "objects") {
      return c.Error(key, "unknown field (expected \"name\" or \"objects\")");
    }
  }
  auto objects = doc.find("objects");
  if (objects == doc.end() || !objects->is_array()) {
    return c.Error(objects == doc.end() ? "" : "objects", "expected an \"objects\" array");
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < objects->size(); ++i) {
    const json& o = (*objects)[i];
    std::string path = absl::StrCat("objects[", i, "]");
    if (!o.is_object()) return c.Error(path, "expected an object with name, category and pose");
    SceneObject obj;
    obj.line = c.LineOf(path);
    if (absl::Status s = ReadName(c, o, path, "name", &obj.name); !s.ok()) return s;
    if (absl::Status s = ReadName(c, o, path, "category", &obj.category); !s.ok()) return s;
    if (!seen.insert(obj.name).second) {
      return c.Error(path + ".name", absl::StrCat("duplicate object name '", obj.name, "'"));
    }
    for (const auto& [key, value] : o.items()) {
      if (key != "name" && key != "category" && key != "pose" && key != "attributes") {
        return c.Error(path + "." + key,
                       "unknown field (expected name, category, pose or attributes)");
      }
    }
    auto pose = o.find("pose");
    if (pose == o.end()) return c.Error(path, "missing \"pose\"");
    if (!pose->is_object()) return c.Error(path + ".pose", "expected an object");
    auto position = pose->find("position");
    if (position == pose->end()) return c.Error(path + ".pose", "missing \"position\"");
    if (absl::Status s =
            ReadNumbers(c, *position, path + ".pose.position", 3, obj.pose.position.data());
        !s.ok()) {
      return s;
    }
    if (auto q = pose->find("orientation"); q != pose->end()) {
      if (absl::Status s =
              ReadNumbers(c, *q, path + ".pose.orientation", 4, obj.pose.orientation.data());
          !s.ok()) {
        return s;
      }
      double norm = 0;
      for (double v : obj.pose.orientation) norm += v * v;
      norm = std::sqrt(norm);
      if (norm < 1e-9) {
        return c.Error(path + ".pose.orientation", "the quaternion (w, x, y, z) must not be zero");
      }
      for (double& v : obj.pose.orientation) v /= norm;
    }
    for (const auto& [key, value] : pose->items()) {
      if (key != "position" && key != "orientation") {
        return c.Error(path + ".pose." + key, "unknown field (expected position or orientation)");
      }
    }
    if (auto attrs = o.find("attributes"); attrs != o.end()) {
      if (!attrs->is_object()) return c.Error(path + ".attributes", "expected an object");
      for (const auto& [key, value] : attrs->items()) {
        if (!value.is_number() || !std::isfinite(value.get<double>())) {
          return c.Error(path + ".attributes." + key, "expected a finite number");
        }
        obj.attributes[key] = value.get<double>();
      }
    }
    scene.objects.push_back(std::move(obj));
  }
  return scene;
}

absl::StatusOr<Scene> LoadScene(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read scene file '", path.string(), "'"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseScene(text, path.string());
}

std::string SceneToJson(const Scene& scene) {
  json doc;
  if (!scene.name.empty()) doc["name"] = scene.name;
  doc["objects"] = json::array();
  for (const auto& o : scene.objects) {
    json j;
    j["name"] = o.name;
    j["category"] = o.category;
    j["pose"]["position"] = o.pose.position;
    j["pose"]["orientation"] = o.pose.orientation;
    if (!o.attributes.empty()) j["attributes"] = o.attributes;
    doc["objects"].push_back(std::move(j));
  }
  return doc.dump(2) + "\n";
}

}  // namespace roar::exec
