// Plan validation on the lifted model: states are sets of ground atoms,
// conditions are evaluated recursively, quantifiers range over objects.
#include "roar/planner/validator.h"

#include <map>
#include <set>

#include "absl/strings/str_cat.h"

namespace roar::planner {
namespace {

using K = Condition::Kind;

class Evaluator {
 public:
  Evaluator(const Domain& d, const Problem& p) : d_(d), p_(p) {}

  std::set<GroundAtom> state;

  int Resolve(const Term& t, const std::vector<int>& b) const {
    return t.is_variable() ? b[t.index] : t.index;
  }

  bool HoldsAtom(const Atom& a, const std::vector<int>& b) const {
    if (a.predicate == Atom::kEquality) return Resolve(a.args[0], b) == Resolve(a.args[1], b);
    GroundAtom g{a.predicate, {}};
    for (const Term& t : a.args) g.args.push_back(Resolve(t, b));
    return state.count(g) > 0;
  }

  std::vector<int> ObjectsOf(const TypeSet& type) const {
    std::vector<int> out;
    for (size_t o = 0; o < p_.objects.size(); ++o) {
      if (d_.Fits(p_.objects[o].type, type)) out.push_back(static_cast<int>(o));
    }
    return out;
  }

  // Calls f for every binding of `vars` (extending b); stops when f says so.
  template <typename F>
  bool ForEachBinding(const std::vector<int>& vars, const std::vector<Variable>& scope,
                      std::vector<int>& b, size_t k, F&& f) const {
    if (k == vars.size()) return f();
    for (int o : ObjectsOf(scope[vars[k]].type)) {
      b[vars[k]] = o;
      if (!ForEachBinding(vars, scope, b, k + 1, f)) {
        b[vars[k]] = -1;
        return false;
      }
    }
    b[vars[k]] = -1;
    return true;
  }

  bool Holds(const Condition& c, const std::vector<Variable>& scope, std::vector<int>& b) const {
    switch (c.kind) {
      case K::kTrue:
        return true;
      case K::kFalse:
        return false;
      case K::kAtom:
        return HoldsAtom(c.atom, b);
      case K::kNot:
        return !Holds(c.children[0], scope, b);
      case K::kAnd:
        for (const Condition& ch : c.children) {
          if (!Holds(ch, scope, b)) return false;
        }
        return true;
      case K::kOr:
        for (const Condition& ch : c.children) {
          if (Holds(ch, scope, b)) return true;
        }
        return false;
      case K::kImply:
        return !Holds(c.children[0], scope, b) || Holds(c.children[1], scope, b);
      case K::kExists: {
        bool found = false;
        ForEachBinding(c.variables, scope, b, 0, [&] {
          found = Holds(c.children[0], scope, b);
          return !found;
        });
        return found;
      }
      case K::kForall: {
        bool all = true;
        ForEachBinding(c.variables, scope, b, 0, [&] {
          all = Holds(c.children[0], scope, b);
          return all;
        });
        return all;
      }
    }
    return false;
  }

  // The condition with the bound variables replaced by their objects.
  Condition Bind(const Condition& c, const std::vector<int>& b) const {
    Condition out = c;
    if (out.kind == K::kAtom) {
      for (Term& t : out.atom.args) {
        if (t.is_variable() && b[t.index] >= 0) t = Term::Obj(b[t.index]);
      }
    }
    for (Condition& ch : out.children) ch = Bind(ch, b);
    return out;
  }

  // The first failing conjunct of a condition known to fail, as text.
  std::string Explain(const Condition& c, const std::vector<Variable>& scope,
                      std::vector<int>& b) const {
    if (c.kind == K::kAnd) {
      for (const Condition& ch : c.children) {
        if (!Holds(ch, scope, b)) return Explain(ch, scope, b);
      }
    }
    return ConditionToString(d_, &p_, Bind(c, b), &scope);
  }

 private:
  const Domain& d_;
  const Problem& p_;
};

}  // namespace

ValidationResult ValidatePlan(const Domain& domain, const Problem& problem,
                              const std::vector<PlanStep>& plan) {
  ValidationResult r;
  Evaluator ev(domain, problem);
  ev.state.insert(problem.init.begin(), problem.init.end());
  std::map<std::pair<int, std::vector<int>>, double> values;
  for (const FunctionValue& v : problem.init_values) values[{v.function, v.args}] = v.value;
  double cost = 0;
  auto fail = [&](int step, std::string condition, std::string why) {
    r.cost = static_cast<int64_t>(cost);
    r.failed_step = step;
    r.failed_condition = std::move(condition);
    r.message =
        step >= 0 ? absl::StrCat("step ", step + 1, " ", plan[step].ToString(), ": ", why) : why;
    r.final_state.assign(ev.state.begin(), ev.state.end());
    return r;
  };
  for (size_t i = 0; i < plan.size(); ++i) {
    const int step = static_cast<int>(i);
    const PlanStep& s = plan[i];
    int ai = domain.FindAction(s.action);
    if (ai < 0) return fail(step, "", absl::StrCat("unknown action '", s.action, "'"));
    const Action& a = domain.actions[ai];
    if (static_cast<int>(s.args.size()) != a.num_parameters) {
      return fail(step, "",
                  absl::StrCat("action '", a.name, "' takes ", a.num_parameters,
                               " arguments, the step has ", s.args.size()));
    }
    std::vector<int> b(a.variables.size(), -1);
    for (int k = 0; k < a.num_parameters; ++k) {
      int o = problem.FindObject(s.args[k]);
      if (o < 0) return fail(step, "", absl::StrCat("unknown object '", s.args[k], "'"));
      if (!domain.Fits(problem.objects[o].type, a.variables[k].type)) {
        return fail(step, "",
                    absl::StrCat("object '", s.args[k], "' does not fit the type of ",
                                 a.variables[k].name));
      }
      b[k] = o;
    }
    if (!ev.Holds(a.precondition, a.variables, b)) {
      std::string what = ev.Explain(a.precondition, a.variables, b);
      return fail(step, what, absl::StrCat("precondition ", what, " is false"));
    }
    // Effects are computed in the state before the step: deletes, then adds.
    std::vector<GroundAtom> adds, dels;
    for (const Effect& e : a.effects) {
      ev.ForEachBinding(e.variables, a.variables, b, 0, [&] {
        if (ev.Holds(e.condition, a.variables, b)) {
          GroundAtom g{e.atom.predicate, {}};
          for (const Term& t : e.atom.args) g.args.push_back(ev.Resolve(t, b));
          (e.is_delete ? dels : adds).push_back(std::move(g));
        }
        return true;
      });
    }
    for (const GroundAtom& g : dels) ev.state.erase(g);
    for (const GroundAtom& g : adds) ev.state.insert(g);
    if (!problem.minimize_total_cost) {
      cost += 1;
      continue;
    }
    for (const NumericExpr& x : a.cost) {
      if (x.kind == NumericExpr::Kind::kNumber) {
        cost += x.number;
        continue;
      }
      std::vector<int> args;
      for (const Term& t : x.args) args.push_back(ev.Resolve(t, b));
      auto it = values.find({x.function, args});
      if (it == values.end()) {
        std::string term = "(" + domain.functions[x.function].name;
        for (int o : args) term += " " + problem.objects[o].name;
        term += ")";
        return fail(step, term, absl::StrCat("the cost ", term, " is undefined"));
      }
      cost += it->second;
    }
  }
  r.cost = static_cast<int64_t>(cost);
  std::vector<int> gb(problem.goal_variables.size(), -1);
  if (!ev.Holds(problem.goal, problem.goal_variables, gb)) {
    std::string what = ev.Explain(problem.goal, problem.goal_variables, gb);
    return fail(-1, what, absl::StrCat("the goal is not reached: ", what, " is false"));
  }
  r.valid = true;
  r.message = absl::StrCat("valid plan: ", plan.size(), plan.size() == 1 ? " step" : " steps",
                           ", cost ", r.cost);
  r.final_state.assign(ev.state.begin(), ev.state.end());
  return r;
}

}  // namespace roar::planner
