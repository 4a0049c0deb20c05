// Problem and plan edits for object substitution.
#include "roar/planner/problem_edit.h"

#include <algorithm>
#include <set>

#include "absl/strings/str_cat.h"

namespace roar::planner {
namespace {

void ReplaceInCondition(Condition* c, int from, int to) {
  for (Term& t : c->atom.args) {
    if (!t.is_variable() && t.index == from) t.index = to;
  }
  for (Condition& ch : c->children) ReplaceInCondition(&ch, from, to);
}

// Calls f(atom, negated) for every atom of a condition.
template <typename F>
void ForEachAtom(const Condition& c, bool negated, F&& f) {
  if (c.kind == Condition::Kind::kAtom) f(c.atom, negated);
  for (size_t i = 0; i < c.children.size(); ++i) {
    bool neg = negated;
    if (c.kind == Condition::Kind::kNot) neg = !negated;
    if (c.kind == Condition::Kind::kImply && i == 0) neg = !negated;
    ForEachAtom(c.children[i], neg, f);
  }
}

}  // namespace

absl::Status AddObject(const Domain& domain, Problem* problem, const std::string& name,
                       const std::string& type) {
  int t = domain.FindType(type);
  if (t < 0) return absl::NotFoundError(absl::StrCat("unknown type '", type, "'"));
  int o = problem->FindObject(name);
  if (o >= 0) {
    if (problem->objects[o].type == t) return absl::OkStatus();
    return absl::AlreadyExistsError(absl::StrCat("object '", name, "' exists with type '",
                                                 domain.types[problem->objects[o].type].name, "'"));
  }
  problem->objects.push_back({name, t});
  return absl::OkStatus();
}

absl::Status AddInitialAtom(const Domain& domain, Problem* problem, const std::string& predicate,
                            const std::vector<std::string>& args) {
  int p = domain.FindPredicate(predicate);
  if (p < 0) return absl::NotFoundError(absl::StrCat("unknown predicate '", predicate, "'"));
  if (args.size() != domain.predicates[p].parameters.size()) {
    return absl::InvalidArgumentError(absl::StrCat("predicate '", predicate, "' takes ",
                                                   domain.predicates[p].parameters.size(),
                                                   " arguments, got ", args.size()));
  }
  GroundAtom g{p, {}};
  for (const std::string& a : args) {
    int o = problem->FindObject(a);
    if (o < 0) return absl::NotFoundError(absl::StrCat("unknown object '", a, "'"));
    g.args.push_back(o);
  }
  if (std::find(problem->init.begin(), problem->init.end(), g) == problem->init.end()) {
    problem->init.push_back(std::move(g));
  }
  return absl::OkStatus();
}

absl::Status ReplaceObject(const Domain& domain, Problem* problem, const std::string& from,
                           const std::string& to) {
  int f = problem->FindObject(from);
  if (f < 0) return absl::NotFoundError(absl::StrCat("unknown object '", from, "'"));
  if (f < static_cast<int>(domain.constants.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", from, "' is a constant of the domain and cannot be replaced"));
  }
  int t = problem->FindObject(to);
  if (t < 0) {
    problem->objects[f].name = to;
    return absl::OkStatus();
  }
  if (t == f) return absl::OkStatus();
  for (GroundAtom& a : problem->init) std::replace(a.args.begin(), a.args.end(), f, t);
  for (FunctionValue& v : problem->init_values) std::replace(v.args.begin(), v.args.end(), f, t);
  ReplaceInCondition(&problem->goal, f, t);
  // Replacing may merge atoms; keep the initial state free of duplicates.
  std::set<GroundAtom> seen;
  std::erase_if(problem->init, [&](const GroundAtom& a) { return !seen.insert(a).second; });
  return absl::OkStatus();
}

int ReplaceObject(std::vector<PlanStep>* plan, const std::string& from, const std::string& to) {
  int n = 0;
  for (PlanStep& s : *plan) {
    for (std::string& a : s.args) {
      if (a == from) {
        a = to;
        ++n;
      }
    }
  }
  return n;
}

std::vector<std::string> ObjectsInPlan(const std::vector<PlanStep>& plan) {
  std::set<std::string> all;
  for (const PlanStep& s : plan) all.insert(s.args.begin(), s.args.end());
  return {all.begin(), all.end()};
}

absl::StatusOr<std::vector<std::vector<PredicateUse>>> ParameterPredicates(
    const Domain& domain, const std::string& action) {
  int ai = domain.FindAction(action);
  if (ai < 0) return absl::NotFoundError(absl::StrCat("unknown action '", action, "'"));
  const Action& a = domain.actions[ai];
  std::vector<std::vector<PredicateUse>> out(a.num_parameters);
  ForEachAtom(a.precondition, false, [&](const Atom& atom, bool negated) {
    if (atom.predicate == Atom::kEquality) return;
    for (size_t i = 0; i < atom.args.size(); ++i) {
      const Term& t = atom.args[i];
      if (t.is_variable() && t.index < a.num_parameters) {
        out[t.index].push_back(
            {domain.predicates[atom.predicate].name, static_cast<int>(i), negated});
      }
    }
  });
  return out;
}

std::vector<ObjectRequirement> RequirementsOf(const Domain& domain,
                                              const std::vector<PlanStep>& plan,
                                              const std::string& object) {
  std::vector<ObjectRequirement> out;
  for (size_t s = 0; s < plan.size(); ++s) {
    int ai = domain.FindAction(plan[s].action);
    if (ai < 0) continue;
    const Action& a = domain.actions[ai];
    if (static_cast<int>(plan[s].args.size()) != a.num_parameters) continue;
    for (int k = 0; k < a.num_parameters; ++k) {
      if (plan[s].args[k] != object) continue;
      ForEachAtom(a.precondition, false, [&](const Atom& atom, bool negated) {
        if (atom.predicate == Atom::kEquality) return;
        bool mentions = std::any_of(atom.args.begin(), atom.args.end(),
                                    [&](const Term& t) { return t.is_variable() && t.index == k; });
        if (!mentions) return;
        ObjectRequirement r{static_cast<int>(s),
                            a.name,
                            a.variables[k].name,
                            domain.predicates[atom.predicate].name,
                            {},
                            negated};
        for (const Term& t : atom.args) {
          if (!t.is_variable()) {
            r.args.push_back(domain.constants[t.index].name);
          } else if (t.index < a.num_parameters) {
            r.args.push_back(plan[s].args[t.index]);
          } else {
            r.args.push_back(a.variables[t.index].name);
          }
        }
        out.push_back(std::move(r));
      });
    }
  }
  return out;
}

}  // namespace roar::planner
