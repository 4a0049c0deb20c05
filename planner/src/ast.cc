// Look-ups and PDDL printing for the lifted model.
#include "roar/planner/ast.h"

#include <algorithm>

namespace roar::planner {
namespace {

template <typename T>
int FindByName(const std::vector<T>& v, const std::string& name) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::string TermToString(const Domain& domain, const Problem* problem, const Term& t,
                         const std::vector<Variable>* scope) {
  if (t.is_variable()) {
    if (scope && t.index < static_cast<int>(scope->size())) return (*scope)[t.index].name;
    return "?v" + std::to_string(t.index);
  }
  if (problem && t.index < static_cast<int>(problem->objects.size())) {
    return problem->objects[t.index].name;
  }
  if (t.index < static_cast<int>(domain.constants.size())) return domain.constants[t.index].name;
  return "#" + std::to_string(t.index);
}

}  // namespace

int Domain::FindType(const std::string& n) const { return FindByName(types, n); }
int Domain::FindPredicate(const std::string& n) const { return FindByName(predicates, n); }
int Domain::FindFunction(const std::string& n) const { return FindByName(functions, n); }
int Domain::FindAction(const std::string& n) const { return FindByName(actions, n); }
int Domain::FindConstant(const std::string& n) const { return FindByName(constants, n); }
int Problem::FindObject(const std::string& n) const { return FindByName(objects, n); }

bool Domain::IsSubtype(int type, int ancestor) const {
  if (type == ancestor || ancestor == 0) return true;
  // Iterative search; the parser rejects cycles, the visited set guards anyway.
  std::vector<int> stack{type};
  std::vector<bool> seen(types.size(), false);
  while (!stack.empty()) {
    int t = stack.back();
    stack.pop_back();
    if (t == ancestor) return true;
    if (t < 0 || t >= static_cast<int>(types.size()) || seen[t]) continue;
    seen[t] = true;
    for (int p : types[t].parents) stack.push_back(p);
  }
  return false;
}

bool Domain::Fits(int type, const TypeSet& set) const {
  return std::any_of(set.begin(), set.end(), [&](int t) { return IsSubtype(type, t); });
}

bool Domain::HasRequirement(const std::string& req) const {
  return std::find(requirements.begin(), requirements.end(), req) != requirements.end();
}

std::string AtomToString(const Domain& domain, const Problem* problem, const Atom& atom,
                         const std::vector<Variable>* scope) {
  std::string s = "(";
  s += atom.predicate == Atom::kEquality ? "=" : domain.predicates[atom.predicate].name;
  for (const Term& t : atom.args) s += " " + TermToString(domain, problem, t, scope);
  return s + ")";
}

std::string GroundAtomToString(const Domain& domain, const Problem& problem,
                               const GroundAtom& atom) {
  std::string s = "(";
  s += atom.predicate == Atom::kEquality ? "=" : domain.predicates[atom.predicate].name;
  for (int o : atom.args) s += " " + problem.objects[o].name;
  return s + ")";
}

std::string ConditionToString(const Domain& domain, const Problem* problem, const Condition& c,
                              const std::vector<Variable>* scope) {
  using K = Condition::Kind;
  auto children = [&](const char* op) {
    std::string s = std::string("(") + op;
    for (const Condition& ch : c.children) s += " " + ConditionToString(domain, problem, ch, scope);
    return s + ")";
  };
  auto quantifier = [&](const char* op) {
    std::string s = std::string("(") + op + " (";
    for (size_t i = 0; i < c.variables.size(); ++i) {
      if (i) s += " ";
      s += scope ? (*scope)[c.variables[i]].name : "?v" + std::to_string(c.variables[i]);
    }
    return s + ") " + ConditionToString(domain, problem, c.children[0], scope) + ")";
  };
  switch (c.kind) {
    case K::kTrue:
      return "(and)";
    case K::kFalse:
      return "(or)";
    case K::kAtom:
      return AtomToString(domain, problem, c.atom, scope);
    case K::kNot:
      return children("not");
    case K::kAnd:
      return children("and");
    case K::kOr:
      return children("or");
    case K::kImply:
      return children("imply");
    case K::kExists:
      return quantifier("exists");
    case K::kForall:
      return quantifier("forall");
  }
  return "";
}

}  // namespace roar::planner
