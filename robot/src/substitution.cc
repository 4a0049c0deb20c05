// Object substitution (paper, Alg. 1) against a live ROAR server.
#include "roar/robot/substitution.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "roar/client/client.h"
#include "roar/common/status.h"
#include "roar/planner/problem_edit.h"
#include "roar/planner/validator.h"

namespace roar::robot {
namespace {

using Clock = std::chrono::steady_clock;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// One affordance predicate of the domain with its ROAR definition.
struct AffordanceColumn {
  std::string name;  // ROAR's spelling, e.g. "cutWith"
  std::string action;
  std::string role;
};

// What ROAR says about one (object, affordance) cell.
struct Held {
  bool held = false;
  AffordanceEvidence evidence;
};

// ROAR's affordance facts for a set of objects, fetched once.
class AffordanceTable {
 public:
  // Maps the domain's affordance predicates to ROAR's (action, role).
  // `categories` (object -> category) let ROAR infer objects it has never
  // observed from the lexicon by their category when it does not know the name.
  static absl::StatusOr<AffordanceTable> Fetch(const std::vector<std::string>& affordances,
                                               const std::set<std::string>& objects,
                                               const std::map<std::string, std::string>& categories,
                                               Client& client, const SubstitutionOptions& options) {
    AffordanceTable t;
    ROAR_ASSIGN_OR_RETURN(std::vector<v1::Predicate> predicates, client.AllPredicates());
    std::map<std::string, const v1::Predicate*> by_lower;
    for (const auto& p : predicates) by_lower[Lower(p.name())] = &p;
    for (const auto& a : affordances) {
      auto it = by_lower.find(Lower(a));
      if (it == by_lower.end()) {
        return absl::FailedPreconditionError(
            absl::StrCat("the domain's affordance predicate ", a,
                         " is not defined in ROAR (define it: roar predicates define ACTION ROLE ",
                         a, ", or import knowledge that names it)"));
      }
      t.columns_.push_back({it->second->name(), it->second->action(), it->second->role()});
    }
    // One ScoreRelations call per batch of cells (the server's default batch
    // limit is 10,000 cells).
    std::vector<std::pair<std::string, size_t>> cells;
    for (const auto& o : objects) {
      for (size_t c = 0; c < t.columns_.size(); ++c) cells.emplace_back(o, c);
    }
    constexpr size_t kBatch = 5000;
    for (size_t start = 0; start < cells.size(); start += kBatch) {
      v1::ScoreRelationsRequest req;
      req.set_include_inferred(!options.known_only);
      size_t end = std::min(cells.size(), start + kBatch);
      for (size_t i = start; i < end; ++i) {
        auto it = categories.find(cells[i].first);
        if (it != categories.end()) (*req.mutable_categories())[it->first] = it->second;
      }
      for (size_t i = start; i < end; ++i) {
        auto* cell = req.add_cells();
        cell->set_object(cells[i].first);
        cell->set_action(t.columns_[cells[i].second].action);
        cell->set_role(t.columns_[cells[i].second].role);
      }
      ROAR_ASSIGN_OR_RETURN(v1::ScoreRelationsResponse resp, client.ScoreRelations(req));
      for (int k = 0; k < resp.scores_size(); ++k) {
        const auto& s = resp.scores(k);
        const auto& [object, column] = cells[start + k];
        Held h;
        h.evidence.predicate = t.columns_[column].name;
        h.evidence.score = s.score();
        h.evidence.confidence = s.confidence();
        h.evidence.inferred = s.provenance() == v1::PROVENANCE_INFERRED;
        h.evidence.model_version = s.model_version();
        h.evidence.lexical_sense = s.lexical_sense();
        h.evidence.inferred_from.assign(s.inferred_from().begin(), s.inferred_from().end());
        h.held = s.provenance() != v1::PROVENANCE_UNKNOWN && s.score() >= options.min_score &&
                 s.confidence() >= options.min_confidence;
        t.cells_[{object, column}] = h;
        if (s.provenance() != v1::PROVENANCE_UNKNOWN) t.known_objects_.insert(object);
      }
    }
    return t;
  }

  // The predicates (PDDL, lower case) ROAR gives `object`.
  std::vector<std::string> HeldBy(const std::string& object) const {
    std::vector<std::string> out;
    for (size_t c = 0; c < columns_.size(); ++c) {
      auto it = cells_.find({object, c});
      if (it != cells_.end() && it->second.held) out.push_back(Lower(columns_[c].name));
    }
    return out;
  }
  // ROAR's spelling of a (lower-case) affordance predicate, or "".
  std::string RoarName(const std::string& lower) const {
    for (const auto& c : columns_) {
      if (Lower(c.name) == lower) return c.name;
    }
    return "";
  }
  bool IsAffordance(const std::string& lower) const { return !RoarName(lower).empty(); }
  // score x confidence of a held (lower-case) affordance, 0 if not held.
  double Strength(const std::string& object, const std::string& lower) const {
    for (size_t c = 0; c < columns_.size(); ++c) {
      if (Lower(columns_[c].name) != lower) continue;
      auto it = cells_.find({object, c});
      if (it == cells_.end() || !it->second.held) return 0;
      return it->second.evidence.score * it->second.evidence.confidence;
    }
    return 0;
  }
  // Whether ROAR knows anything about the object's affordances.
  bool Knows(const std::string& object) const { return known_objects_.count(object) > 0; }

 private:
  std::vector<AffordanceColumn> columns_;
  std::map<std::pair<std::string, size_t>, Held> cells_;
  std::set<std::string> known_objects_;
};

// The prototypical problem plus ROAR's affordance facts for its objects.
absl::StatusOr<planner::Problem> WithAffordances(const planner::Domain& domain,
                                                 planner::Problem problem,
                                                 const AffordanceTable& table) {
  std::vector<std::string> names;
  for (const auto& o : problem.objects) names.push_back(o.name);
  for (const auto& name : names) {
    for (const auto& pred : table.HeldBy(name)) {
      absl::Status s = planner::AddInitialAtom(domain, &problem, pred, {name});
      // An object whose type the predicate does not take keeps its type: the
      // planner would never use the atom anyway.
      if (!s.ok() && s.code() != absl::StatusCode::kInvalidArgument) return s;
    }
  }
  return problem;
}

std::string StepString(const planner::PlanStep& s) {
  return absl::StrCat(s.action, "(", absl::StrJoin(s.args, ","), ")");
}

// Objects of the plan, in order of first use.
std::vector<std::string> PlanObjectsInOrder(const std::vector<planner::PlanStep>& plan) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const auto& step : plan) {
    for (const auto& a : step.args) {
      if (seen.insert(a).second) out.push_back(a);
    }
  }
  return out;
}

// Gives each role of the plan the problem object ROAR is most sure of: a step
// argument bound by affordance predicates is swapped for an object holding
// them with a greater product of score x confidence, if the plan stays valid.
// (A planner picks any object that holds an affordance; the recipe's own
// tools carry the planning domain's evidence too, so they win.)
void PreferStrongest(const planner::Domain& domain, const planner::Problem& problem,
                     const AffordanceTable& table, std::vector<planner::PlanStep>* plan) {
  for (size_t i = 0; i < plan->size(); ++i) {
    auto uses = planner::ParameterPredicates(domain, (*plan)[i].action);
    if (!uses.ok()) continue;
    for (size_t k = 0; k < (*plan)[i].args.size() && k < uses->size(); ++k) {
      std::vector<std::string> preds;
      for (const auto& u : (*uses)[k]) {
        if (!u.negated && table.IsAffordance(u.predicate)) preds.push_back(u.predicate);
      }
      if (preds.empty()) continue;
      auto strength = [&](const std::string& object) {
        double r = 1;
        for (const auto& p : preds) r *= table.Strength(object, p);
        return r;
      };
      double best = strength((*plan)[i].args[k]);
      for (const auto& o : problem.objects) {
        double st = strength(o.name);
        if (st <= best + 1e-12 || o.name == (*plan)[i].args[k]) continue;
        std::vector<planner::PlanStep> trial = *plan;
        trial[i].args[k] = o.name;
        if (planner::ValidatePlan(domain, problem, trial).valid) {
          *plan = std::move(trial);
          best = st;
        }
      }
    }
  }
}

}  // namespace

absl::StatusOr<std::vector<std::string>> DeclaredAffordances(const std::string& domain_path,
                                                             const planner::Domain& domain) {
  std::ifstream in(domain_path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read domain file '", domain_path, "'"));
  std::vector<std::string> out;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    auto pos = line.find("roar:affordances");
    auto semicolon = line.find(';');
    if (pos == std::string::npos || semicolon == std::string::npos || semicolon > pos) continue;
    std::istringstream words(line.substr(pos + std::string("roar:affordances").size()));
    std::string w;
    while (words >> w) {
      int p = domain.FindPredicate(Lower(w));
      if (p < 0 || domain.predicates[p].parameters.size() != 1) {
        return absl::InvalidArgumentError(
            absl::StrCat(domain_path, ":", number, ": affordance predicate '", w,
                         "' is not a one-argument predicate of the domain"));
      }
      out.push_back(w);
    }
  }
  if (out.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(domain_path,
                     ": declares no affordance predicates (add a comment line "
                     "'; roar:affordances PRED ...' naming them)"));
  }
  return out;
}

std::vector<std::string> AffordanceAtomsIn(const planner::Domain& domain,
                                           const planner::Problem& problem,
                                           const std::vector<std::string>& affordances) {
  std::set<std::string> lower;
  for (const auto& a : affordances) lower.insert(Lower(a));
  std::vector<std::string> out;
  for (const auto& atom : problem.init) {
    if (lower.count(domain.predicates[atom.predicate].name)) {
      out.push_back(planner::GroundAtomToString(domain, problem, atom));
    }
  }
  return out;
}

absl::StatusOr<SubstitutionResult> PlanWithSubstitution(const planner::Domain& domain,
                                                        const std::vector<std::string>& affordances,
                                                        const planner::Problem& problem,
                                                        const exec::Scene& scene, Client& client,
                                                        const SubstitutionOptions& options) {
  auto started = Clock::now();
  SubstitutionResult result;
  // Every name the planner sees is lower case.
  std::vector<std::string> scene_names;
  for (const auto& n : scene.Names()) scene_names.push_back(Lower(n));
  // Categories of the scene's objects, for those ROAR has never observed.
  std::map<std::string, std::string> categories;
  for (const auto& o : scene.objects) {
    if (!o.category.empty() && Lower(o.category) != Lower(o.name)) {
      categories[Lower(o.name)] = Lower(o.category);
    }
  }
  std::set<std::string> in_scene(scene_names.begin(), scene_names.end());

  // Affordance facts for the problem's and the scene's objects, in one go.
  auto t0 = Clock::now();
  std::set<std::string> objects(in_scene.begin(), in_scene.end());
  for (const auto& o : problem.objects) objects.insert(o.name);
  ROAR_ASSIGN_OR_RETURN(AffordanceTable table,
                        AffordanceTable::Fetch(affordances, objects, categories, client, options));
  for (const auto& n : scene_names) {
    if (!table.Knows(n)) result.unknown_scene_objects.push_back(n);
  }
  result.fetch_seconds = Since(t0);

  // Plan the prototypical problem.
  planner::Problem base = problem;
  ROAR_ASSIGN_OR_RETURN(planner::Problem initial, WithAffordances(domain, base, table));
  t0 = Clock::now();
  ROAR_ASSIGN_OR_RETURN(planner::PlannerResult planned,
                        planner::Solve(domain, initial, options.planner));
  result.plan_seconds += Since(t0);
  if (planned.status != planner::SearchStatus::kSolved) {
    std::vector<std::string> unknown;
    for (const auto& o : problem.objects) {
      if (!table.Knows(o.name) && o.type != 0) unknown.push_back(o.name);
    }
    result.explanation = absl::StrCat(
        "the prototypical problem has no plan with what ROAR knows (",
        std::string(planner::SearchStatusName(planned.status)), ")",
        unknown.empty()
            ? ""
            : absl::StrCat("; ROAR knows no affordance of ", absl::StrJoin(unknown, ", ")));
    result.total_seconds = Since(started);
    return result;
  }
  PreferStrongest(domain, initial, table, &planned.plan);
  result.prototypical_plan = planned.plan;
  std::vector<planner::PlanStep> plan = planned.plan;
  planner::Problem current = base;  // substitutes in, no affordance facts

  // Substitute, one missing object at a time (a re-planned step may name
  // another missing object, so the loop looks again until none is left).
  t0 = Clock::now();
  std::set<std::string> handled;
  for (int round = 0; round < 32; ++round) {
    std::string m;
    for (const auto& o : PlanObjectsInOrder(plan)) {
      if (!in_scene.count(o) && !handled.count(o)) {
        m = o;
        break;
      }
    }
    if (m.empty()) break;
    handled.insert(m);
    if (std::find(result.missing.begin(), result.missing.end(), m) == result.missing.end()) {
      result.missing.push_back(m);
    }
    Substitution sub;
    sub.missing = m;
    std::set<std::string> needed;
    std::set<std::string> steps;
    for (const auto& req : planner::RequirementsOf(domain, plan, m)) {
      steps.insert(StepString(plan[req.step]));
      if (req.negated || !table.IsAffordance(req.predicate)) continue;
      std::string roar_name = table.RoarName(req.predicate);
      if (needed.insert(roar_name).second) sub.required.push_back(roar_name);
    }
    for (const auto& step : plan) {
      if (std::find(step.args.begin(), step.args.end(), m) != step.args.end()) {
        sub.used_by.push_back(StepString(step));
      }
    }
    if (sub.required.empty()) {
      result.explanation = absl::StrCat(
          m, " is missing from the scene, and the plan (", absl::StrJoin(sub.used_by, ", "),
          ") requires no affordance of it, so ROAR cannot tell what may replace it");
      result.substitutions.push_back(std::move(sub));
      result.substitution_seconds = Since(t0);
      result.total_seconds = Since(started);
      return result;
    }
    v1::FindSubstitutesRequest req;
    req.set_missing_object(m);
    for (const auto& p : sub.required) req.add_required_predicates(p);
    for (const auto& n : scene_names) req.add_scene_objects(n);
    req.set_min_score(options.min_score);
    req.set_min_confidence(options.min_confidence);
    req.set_include_inferred(!options.known_only);
    for (const auto& [object, category] : categories) {
      (*req.mutable_scene_categories())[object] = category;
    }
    ROAR_ASSIGN_OR_RETURN(v1::FindSubstitutesResponse found, client.FindSubstitutes(req));
    sub.unmet.assign(found.unmet_predicates().begin(), found.unmet_predicates().end());
    for (const auto& match : found.substitutes()) {
      Candidate c;
      c.object = match.object();
      c.rank = match.rank();
      for (const auto& ev : match.evidence()) {
        c.evidence.push_back(AffordanceEvidence{
            ev.predicate(), ev.score(), ev.confidence(), ev.provenance() == v1::PROVENANCE_INFERRED,
            ev.model_version(), ev.lexical_sense(),
            std::vector<std::string>(ev.inferred_from().begin(), ev.inferred_from().end())});
      }
      sub.candidates.push_back(std::move(c));
    }
    // Try the candidates best first: the updated plan must stay valid for
    // the updated problem; if it does not, plan again with the candidate.
    for (auto& c : sub.candidates) {
      planner::Problem trial = current;
      if (absl::Status s = planner::ReplaceObject(domain, &trial, m, Lower(c.object)); !s.ok()) {
        c.verdict = absl::StrCat("cannot replace ", m, ": ", std::string(s.message()));
        continue;
      }
      auto with = WithAffordances(domain, trial, table);
      if (!with.ok()) {
        c.verdict = std::string(with.status().message());
        continue;
      }
      std::vector<planner::PlanStep> updated = plan;
      planner::ReplaceObject(&updated, m, Lower(c.object));
      planner::ValidationResult v = planner::ValidatePlan(domain, *with, updated);
      if (v.valid) {
        c.accepted = true;
        c.verdict = "the updated plan is valid";
      } else {
        auto t_plan = Clock::now();
        auto again = planner::Solve(domain, *with, options.planner);
        result.plan_seconds += Since(t_plan);
        if (again.ok() && again->status == planner::SearchStatus::kSolved) {
          c.accepted = true;
          c.verdict = absl::StrCat("the updated plan is invalid (", v.message, "); re-planned");
          updated = again->plan;
        } else {
          c.verdict = absl::StrCat("breaks the plan: ", v.message, "; no plan with it either");
        }
      }
      if (c.accepted) {
        sub.chosen = c.object;
        current = std::move(trial);
        plan = std::move(updated);
        break;
      }
    }
    if (sub.chosen.empty()) {
      if (!sub.unmet.empty()) {
        result.explanation = absl::StrCat("no plan: ", m, " is missing and no scene object holds ",
                                          absl::StrJoin(sub.unmet, ", "), " (needed by ",
                                          absl::StrJoin(sub.used_by, ", "), ")");
      } else if (sub.candidates.empty()) {
        result.explanation =
            absl::StrCat("no plan: ", m, " is missing and no single scene object holds all of ",
                         absl::StrJoin(sub.required, ", "), " (needed by ",
                         absl::StrJoin(sub.used_by, ", "), ")");
      } else {
        std::vector<std::string> why;
        for (const auto& c : sub.candidates) why.push_back(absl::StrCat(c.object, ": ", c.verdict));
        result.explanation =
            absl::StrCat("no plan: ", m, " is missing and every candidate breaks the plan (",
                         absl::StrJoin(why, "; "), ")");
      }
      result.substitutions.push_back(std::move(sub));
      result.substitution_seconds = Since(t0);
      result.total_seconds = Since(started);
      return result;
    }
    result.substitutions.push_back(std::move(sub));
  }
  // The final plan is checked once more, against the final problem.
  ROAR_ASSIGN_OR_RETURN(planner::Problem final_problem, WithAffordances(domain, current, table));
  planner::ValidationResult v = planner::ValidatePlan(domain, final_problem, plan);
  result.substitution_seconds = Since(t0);
  if (!v.valid) {
    result.explanation = absl::StrCat("no plan: the updated plan is invalid: ", v.message);
    result.total_seconds = Since(started);
    return result;
  }
  for (const auto& o : PlanObjectsInOrder(plan)) {
    if (!in_scene.count(o)) {
      result.explanation =
          absl::StrCat("no plan: the plan still needs ", o, ", which the scene lacks");
      result.total_seconds = Since(started);
      return result;
    }
  }
  result.has_plan = true;
  result.plan = std::move(plan);
  result.problem = std::move(final_problem);
  result.total_seconds = Since(started);
  return result;
}

}  // namespace roar::robot
