// The world as the planner's state: percepts of an arm backend mapped to a domain's state
// predicates by the scenario's mapping file, compared with the problem, and the goal checked.
#include "roar/robot/perception.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "roar/exec/effects.h"
#include "roar/planner/problem_edit.h"
#include "roar/planner/validator.h"

namespace roar::robot {
namespace {

using json = nlohmann::json;

// A piece resting on another's top may sink this far below it (contact softness, tilt).
constexpr double kRestTolerance = 0.02;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

struct PerceptInfo {
  Percept percept;
  const char* name;
  int arity;
};

constexpr PerceptInfo kPercepts[] = {
    {Percept::kSupportedBy, "supported_by", 2},
    {Percept::kOnGround, "on_ground", 1},
    {Percept::kInside, "inside", 2},
    {Percept::kHandEmpty, "hand_empty", 1},
    {Percept::kHolding, "holding", 2},
    {Percept::kInPieces, "in_pieces", 1},
    {Percept::kContainsSomething, "contains_something", 1},
};

const PerceptInfo* FindPercept(const std::string& name) {
  for (const auto& p : kPercepts) {
    if (name == p.name) return &p;
  }
  return nullptr;
}

const PerceptInfo& InfoOf(Percept p) {
  for (const auto& i : kPercepts) {
    if (i.percept == p) return i;
  }
  return kPercepts[0];
}

std::string KnownPercepts() {
  std::vector<std::string> names;
  for (const auto& p : kPercepts) names.push_back(p.name);
  return absl::StrJoin(names, ", ");
}

std::string Point(const exec::Vec3& p) {
  return absl::StrFormat("(%.2f, %.2f, %.2f)", p[0], p[1], p[2]);
}

// The percepts of one world, evaluated on demand.
class World {
 public:
  World(const exec::ArmBackend& arm, const StateMapping& mapping)
      : arm_(arm), mapping_(mapping), names_(arm.objects()), hand_(arm.manipulator()) {
    for (const auto& n : names_) {
      auto info = arm.Object(n);
      infos_.push_back(info.ok() ? std::optional<exec::ObjectInfo>(*info) : std::nullopt);
    }
    held_ = arm.Held().value_or("");
  }

  const std::vector<std::string>& names() const { return names_; }

  bool Holds(Percept p, int a, int b) const {
    const std::string& an = names_[a];
    switch (p) {
      case Percept::kSupportedBy: {
        if (a == b || an == hand_ || names_[b] == hand_ || !infos_[a] || !infos_[b]) return false;
        if (an == held_) return false;
        return arm_.Touching(an, names_[b]) &&
               infos_[a]->min[2] >= infos_[b]->max[2] - kRestTolerance;
      }
      case Percept::kOnGround:
        return an != hand_ && an != held_ && infos_[a] && !infos_[a]->fixed &&
               infos_[a]->min[2] <= mapping_.ground_height;
      case Percept::kInside: {
        if (a == b || an == hand_ || names_[b] == hand_ || !infos_[a] || !infos_[b]) return false;
        if (!infos_[b]->container || infos_[a]->parts.empty()) return false;
        int n = exec::PartsInside(*infos_[b], *infos_[a]);
        return n > 0 && 2 * n >= static_cast<int>(infos_[a]->parts.size());
      }
      case Percept::kHandEmpty:
        return an == hand_ && held_.empty();
      case Percept::kHolding:
        return an == hand_ && !held_.empty() && names_[b] == held_;
      case Percept::kInPieces:
        return infos_[a] && infos_[a]->cuttable && infos_[a]->pieces > 1;
      case Percept::kContainsSomething:
        for (size_t o = 0; o < names_.size(); ++o) {
          if (Holds(Percept::kInside, static_cast<int>(o), a)) return true;
        }
        return false;
    }
    return false;
  }

  std::string Where(int a) const {
    const std::string& an = names_[a];
    if (an == hand_) return held_.empty() ? "holding nothing" : absl::StrCat("holding ", held_);
    if (an == held_) return absl::StrCat("held by ", hand_);
    if (!infos_[a]) return "nowhere the backend can tell";
    std::vector<std::string> where;
    for (size_t b = 0; b < names_.size(); ++b) {
      if (Holds(Percept::kInside, a, static_cast<int>(b))) {
        where.push_back(absl::StrCat("inside ", names_[b]));
      }
    }
    for (size_t b = 0; b < names_.size(); ++b) {
      if (Holds(Percept::kSupportedBy, a, static_cast<int>(b))) {
        where.push_back(absl::StrCat("resting on ", names_[b]));
      }
    }
    if (Holds(Percept::kOnGround, a, a))
      where.push_back(absl::StrCat("on the ", mapping_.ground_name));
    if (where.empty()) where.push_back("resting on nothing the scene names");
    return absl::StrCat(absl::StrJoin(where, ", "), " at ", Point(infos_[a]->pose.position));
  }

 private:
  const exec::ArmBackend& arm_;
  const StateMapping& mapping_;
  std::vector<std::string> names_;
  std::string hand_, held_;
  std::vector<std::optional<exec::ObjectInfo>> infos_;
};

}  // namespace

bool StateMapping::Perceives(const std::string& predicate) const {
  return std::any_of(predicates.begin(), predicates.end(),
                     [&](const PredicateMapping& m) { return m.predicate == predicate; });
}

absl::StatusOr<StateMapping> ParseStateMapping(const std::string& text, const std::string& source,
                                               const planner::Domain& domain) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": not JSON: ", e.what()));
  }
  if (!doc.is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": expected a JSON object"));
  }
  StateMapping m;
  if (doc.contains("ground")) {
    const json& g = doc["ground"];
    if (!g.is_object()) {
      return absl::InvalidArgumentError(absl::StrCat(source, ": ground: expected an object"));
    }
    if (g.contains("name")) {
      if (!g["name"].is_string()) {
        return absl::InvalidArgumentError(absl::StrCat(source, ": ground.name: expected a string"));
      }
      m.ground_name = g["name"].get<std::string>();
    }
    if (g.contains("height")) {
      if (!g["height"].is_number() || g["height"].get<double>() < 0) {
        return absl::InvalidArgumentError(
            absl::StrCat(source, ": ground.height: expected a number >= 0 (metres)"));
      }
      m.ground_height = g["height"].get<double>();
    }
  }
  if (!doc.contains("predicates") || !doc["predicates"].is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(
        source, ": predicates: expected an object {\"PREDICATE\": {\"percept\": NAME}, ...}"));
  }
  for (const auto& [name, entry] : doc["predicates"].items()) {
    std::string where = absl::StrCat(source, ": predicates.", name);
    std::string lower = Lower(name);
    int p = domain.FindPredicate(lower);
    if (p < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": the domain ", domain.name, " has no predicate '", name, "'"));
    }
    if (!entry.is_object() || !entry.contains("percept") || !entry["percept"].is_string()) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": expected {\"percept\": NAME[, \"unless\": NAME]}"));
    }
    PredicateMapping pm;
    pm.predicate = lower;
    const PerceptInfo* percept = FindPercept(entry["percept"].get<std::string>());
    if (percept == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".percept: unknown percept '",
                                                     entry["percept"].get<std::string>(),
                                                     "' (known: ", KnownPercepts(), ")"));
    }
    int arity = static_cast<int>(domain.predicates[p].parameters.size());
    if (percept->arity != arity) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".percept: ", percept->name, " takes ",
                                                     percept->arity, " objects, ", name, " takes ",
                                                     arity));
    }
    pm.percept = percept->percept;
    if (entry.contains("unless")) {
      const PerceptInfo* unless =
          entry["unless"].is_string() ? FindPercept(entry["unless"].get<std::string>()) : nullptr;
      if (unless == nullptr || unless->arity != arity) {
        return absl::InvalidArgumentError(absl::StrCat(where, ".unless: expected a percept of ",
                                                       arity, " objects (", KnownPercepts(), ")"));
      }
      pm.has_unless = true;
      pm.unless = unless->percept;
    }
    for (const auto& key : entry.items()) {
      if (key.key() != "percept" && key.key() != "unless" && key.key() != "comment") {
        return absl::InvalidArgumentError(
            absl::StrCat(where, ": unknown field '", key.key(), "' (percept, unless, comment)"));
      }
    }
    m.predicates.push_back(pm);
  }
  return m;
}

absl::StatusOr<StateMapping> LoadStateMapping(const std::string& path,
                                              const planner::Domain& domain) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read state mapping '", path, "'"));
  std::stringstream text;
  text << in.rdbuf();
  return ParseStateMapping(text.str(), path, domain);
}

std::string NamedAtom::ToString() const {
  return absl::StrCat("(", predicate, args.empty() ? "" : " ", absl::StrJoin(args, " "), ")");
}

bool PerceivedState::Holds(const NamedAtom& atom) const {
  return std::binary_search(atoms.begin(), atoms.end(), atom);
}

std::string PerceivedState::Where(const std::string& object) const {
  for (const auto& [name, where] : whereabouts) {
    if (Lower(name) == Lower(object)) return where;
  }
  return "not in the scene";
}

PerceivedState Perceive(const exec::ArmBackend& arm, const StateMapping& mapping) {
  World world(arm, mapping);
  PerceivedState out;
  int n = static_cast<int>(world.names().size());
  for (const PredicateMapping& pm : mapping.predicates) {
    int arity = InfoOf(pm.percept).arity;
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < (arity == 2 ? n : 1); ++b) {
        int second = arity == 2 ? b : a;
        if (!world.Holds(pm.percept, a, second)) continue;
        if (pm.has_unless && world.Holds(pm.unless, a, second)) continue;
        NamedAtom atom{pm.predicate, {Lower(world.names()[a])}};
        if (arity == 2) atom.args.push_back(Lower(world.names()[b]));
        out.atoms.push_back(std::move(atom));
      }
    }
  }
  std::sort(out.atoms.begin(), out.atoms.end());
  out.atoms.erase(std::unique(out.atoms.begin(), out.atoms.end()), out.atoms.end());
  for (int a = 0; a < n; ++a) out.whereabouts.emplace_back(world.names()[a], world.Where(a));
  return out;
}

namespace {

std::set<std::string> LowerSet(const std::vector<std::string>& names) {
  std::set<std::string> out;
  for (const auto& n : names) out.insert(Lower(n));
  return out;
}

NamedAtom Named(const planner::Domain& domain, const planner::Problem& problem,
                const planner::GroundAtom& atom) {
  NamedAtom out{domain.predicates[atom.predicate].name, {}};
  for (int a : atom.args) out.args.push_back(problem.objects[a].name);
  return out;
}

}  // namespace

std::vector<StateDisagreement> CompareWithProblem(const planner::Domain& domain,
                                                  const planner::Problem& problem,
                                                  const PerceivedState& perceived,
                                                  const StateMapping& mapping) {
  std::set<std::string> in_world;
  for (const auto& [name, where] : perceived.whereabouts) in_world.insert(Lower(name));
  std::vector<StateDisagreement> out;
  std::set<NamedAtom> said;
  for (const auto& atom : problem.init) {
    NamedAtom named = Named(domain, problem, atom);
    if (!mapping.Perceives(named.predicate)) continue;
    bool all_in_world = std::all_of(named.args.begin(), named.args.end(),
                                    [&](const std::string& a) { return in_world.count(a) > 0; });
    if (!all_in_world) continue;
    said.insert(named);
    if (perceived.Holds(named)) continue;
    const std::string& subject = named.args.empty() ? named.predicate : named.args[0];
    out.push_back({named, true,
                   absl::StrCat("problem says ", named.ToString(), "; the scene has the ", subject,
                                " ", perceived.Where(subject))});
  }
  for (const auto& atom : perceived.atoms) {
    bool of_problem = std::all_of(atom.args.begin(), atom.args.end(),
                                  [&](const std::string& a) { return problem.FindObject(a) >= 0; });
    if (!of_problem || said.count(atom)) continue;
    out.push_back(
        {atom, false,
         absl::StrCat("the scene has ", atom.ToString(), ", which the problem does not say")});
  }
  return out;
}

planner::Problem GroundInPerception(const planner::Domain& domain, const planner::Problem& problem,
                                    const PerceivedState& perceived, const StateMapping& mapping,
                                    const std::vector<std::string>& world_objects) {
  std::set<std::string> in_world = LowerSet(world_objects);
  planner::Problem out = problem;
  out.init.clear();
  for (const auto& atom : problem.init) {
    const std::string& pred = domain.predicates[atom.predicate].name;
    bool all_in_world = std::all_of(atom.args.begin(), atom.args.end(), [&](int a) {
      return in_world.count(problem.objects[a].name) > 0;
    });
    if (mapping.Perceives(pred) && all_in_world) continue;
    out.init.push_back(atom);
  }
  for (const auto& atom : perceived.atoms) {
    bool declared = std::all_of(atom.args.begin(), atom.args.end(), [&](const std::string& a) {
      return out.FindObject(a) >= 0 && in_world.count(a) > 0;
    });
    if (!declared) continue;
    // A type the predicate does not take (a hand "on" something) is not a state of the domain.
    (void)planner::AddInitialAtom(domain, &out, atom.predicate, atom.args);
  }
  return out;
}

std::vector<std::string> FalseGoalParts(const planner::Domain& domain,
                                        const planner::Problem& problem,
                                        const std::vector<planner::GroundAtom>& state) {
  planner::Problem probe = problem;
  probe.init = state;
  std::vector<planner::Condition> parts;
  if (problem.goal.kind == planner::Condition::Kind::kAnd) {
    parts = problem.goal.children;
  } else {
    parts.push_back(problem.goal);
  }
  std::vector<std::string> out;
  for (const auto& part : parts) {
    probe.goal = part;
    if (!planner::ValidatePlan(domain, probe, {}).valid) {
      out.push_back(planner::ConditionToString(domain, &problem, part, &problem.goal_variables));
    }
  }
  return out;
}

}  // namespace roar::robot
