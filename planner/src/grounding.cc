// Grounding by relaxed reachability: a semi-naive Datalog fixpoint over the
// lifted schemas, then instantiation of the reachable operators only.
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

#include "absl/strings/str_cat.h"
#include "normalize.h"
#include "roar/common/status.h"
#include "roar/planner/task.h"
#include "tuple_table.h"

namespace roar::planner {
namespace {

constexpr const char* kStopped = "grounding stopped (time limit or stop request)";

// A precondition disjunct of an action, the unit that is instantiated.
struct EffectSchema {
  int effect = 0;               // index into Action::effects
  Conjunction condition;        // one disjunct of the effect condition
  std::vector<int> vars;        // effect variables not bound by the schema
  int instantiation_rule = -1;  // rule that binds `vars` (when needed)
};

struct Schema {
  int action = 0;
  Conjunction pre;
  // Precondition parts that are not conjunctions of literals (`or`, `imply`,
  // `forall`, ...): reachability ignores them (an over-approximation); they
  // are normalised per instance, once the parameters are bound.
  std::vector<Condition> complex;
  std::vector<int> vars;  // parameters first, then existential variables
  TupleTable instances{0};
  std::vector<EffectSchema> effects;
};

// A Datalog rule: when every body atom is reachable (and the checks hold),
// the heads are reachable; an action rule also records the schema instance.
struct Rule {
  int schema = -1;
  bool records_instance = false;
  std::vector<int> vars;  // every variable to bind
  std::vector<Atom> body;
  std::vector<Literal> checks;  // equalities and negated static atoms
  std::vector<Atom> heads;
};

class Grounder {
 public:
  Grounder(const Domain& d, const Problem& p, const TerminationCondition& stop)
      : d_(d), p_(p), stop_(stop), num_objects_(static_cast<int>(p.objects.size())) {}

  absl::StatusOr<Task> Run() {
    by_type_ = ObjectsByType(d_, p_);
    fluent_.assign(d_.predicates.size(), false);
    for (const Action& a : d_.actions) {
      for (const Effect& e : a.effects) fluent_[e.atom.predicate] = true;
    }
    for (size_t p = 0; p < d_.predicates.size(); ++p) {
      int arity = static_cast<int>(d_.predicates[p].parameters.size());
      facts_.emplace_back(arity);
      index_.emplace_back(static_cast<size_t>(arity) * num_objects_);
    }
    processed_.assign(d_.predicates.size(), 0);
    // The initial atoms first: static ones decide conditions while normalising.
    for (const GroundAtom& a : p_.init) Derive(a.predicate, a.args.data());
    oracle_ = [this](const Atom& a) -> std::optional<bool> {
      if (fluent_[a.predicate]) return std::nullopt;
      tuple_.clear();
      for (const Term& t : a.args) tuple_.push_back(t.index);
      return facts_[a.predicate].Find(tuple_.data()) >= 0;
    };
    ROAR_RETURN_IF_ERROR(BuildSchemas());
    BuildRules();
    std::vector<int> binding;
    for (size_t r = 0; r < rules_.size(); ++r) {
      if (!rules_[r].body.empty()) continue;
      binding.assign(scope_size_[rules_[r].schema], -1);
      std::vector<char> done;
      Match(rules_[r], binding, done, 0, true, [&](std::vector<int>& b) { Fire(rules_[r], b); });
    }
    while (head_ < queue_.size() && !aborted_) {
      auto [pred, id] = queue_[head_++];
      processed_[pred] = id + 1;
      // A copy: firing rules may grow the table under the pointer.
      const int* stored = facts_[pred].Get(id);
      std::vector<int> tuple(stored, stored + facts_[pred].arity());
      for (auto [r, pos] : triggers_[pred]) {
        const Rule& rule = rules_[r];
        binding.assign(scope_size_[rule.schema], -1);
        current_fits_ = &fits_[schemas_[rule.schema].action];
        if (!UnifyIn(rule.body[pos], tuple.data(), binding, nullptr)) continue;
        std::vector<char> done(rule.body.size(), 0);
        done[pos] = 1;
        Match(rule, binding, done, static_cast<int>(rule.body.size()) - 1, true,
              [&](std::vector<int>& b) { Fire(rule, b); });
        if (aborted_) break;
      }
    }
    if (aborted_) return absl::DeadlineExceededError(kStopped);
    return BuildTask();
  }

 private:
  const std::vector<int>& TypeObjects(const TypeSet& set) {
    if (set.size() == 1) return by_type_[set[0]];
    auto it = union_cache_.find(set);
    if (it == union_cache_.end()) it = union_cache_.emplace(set, ObjectsOf(by_type_, set)).first;
    return it->second;
  }

  absl::Status BuildSchemas() {
    for (size_t ai = 0; ai < d_.actions.size(); ++ai) {
      const Action& a = d_.actions[ai];
      fits_.emplace_back();
      for (const Variable& v : a.variables) {
        std::vector<char> f(num_objects_, 0);
        for (int o : TypeObjects(v.type)) f[o] = 1;
        fits_.back().push_back(std::move(f));
      }
      // Conjunctive parts go to the lifted rules; the rest waits for bindings.
      Condition simple;
      simple.kind = Condition::Kind::kAnd;
      std::vector<Condition> complex;
      SplitConjunctive(a.precondition, &simple, &complex);
      ROAR_ASSIGN_OR_RETURN(auto pre, ToDnf(simple, a.variables, by_type_, false, oracle_));
      // Effect conditions are normalised once per action.
      std::vector<std::vector<Conjunction>> effect_dnf;
      for (const Effect& e : a.effects) {
        ROAR_ASSIGN_OR_RETURN(auto dnf, ToDnf(e.condition, a.variables, by_type_, false, oracle_));
        effect_dnf.push_back(std::move(dnf));
      }
      for (Conjunction& conj : pre) {
        Schema s;
        s.action = static_cast<int>(ai);
        for (int v = 0; v < a.num_parameters; ++v) s.vars.push_back(v);
        for (int v : conj.variables) {
          if (std::find(s.vars.begin(), s.vars.end(), v) == s.vars.end()) s.vars.push_back(v);
        }
        s.pre = std::move(conj);
        s.complex = complex;
        s.instances = TupleTable(static_cast<int>(s.vars.size()));
        for (size_t ei = 0; ei < a.effects.size(); ++ei) {
          for (const Conjunction& c : effect_dnf[ei]) {
            EffectSchema es;
            es.effect = static_cast<int>(ei);
            es.condition = c;
            std::vector<int> ev = a.effects[ei].variables;
            ev.insert(ev.end(), c.variables.begin(), c.variables.end());
            for (int v : ev) {
              if (std::find(s.vars.begin(), s.vars.end(), v) == s.vars.end() &&
                  std::find(es.vars.begin(), es.vars.end(), v) == es.vars.end()) {
                es.vars.push_back(v);
              }
            }
            s.effects.push_back(std::move(es));
          }
        }
        schemas_.push_back(std::move(s));
        scope_size_.push_back(static_cast<int>(a.variables.size()));
      }
    }
    return absl::OkStatus();
  }

  static bool IsConjunctive(const Condition& c) {
    using K = Condition::Kind;
    switch (c.kind) {
      case K::kTrue:
      case K::kAtom:
        return true;
      case K::kNot:
        return c.children[0].kind == K::kAtom;
      case K::kAnd:
      case K::kExists:
        return std::all_of(c.children.begin(), c.children.end(), IsConjunctive);
      default:
        return false;
    }
  }
  static void SplitConjunctive(const Condition& c, Condition* simple,
                               std::vector<Condition>* complex) {
    if (c.kind == Condition::Kind::kAnd) {
      for (const Condition& ch : c.children) SplitConjunctive(ch, simple, complex);
    } else if (IsConjunctive(c)) {
      simple->children.push_back(c);
    } else {
      complex->push_back(c);
    }
  }
  static void BindCondition(Condition* c, const std::vector<int>& b) {
    for (Term& t : c->atom.args) {
      if (t.is_variable() && b[t.index] >= 0) t = Term::Obj(b[t.index]);
    }
    for (Condition& ch : c->children) BindCondition(&ch, b);
  }

  // Splits a conjunction into reachable-atom body and exact checks.
  void AddConjunction(const Conjunction& c, Rule* r) {
    for (const Literal& l : c.literals) {
      if (l.atom.predicate == Atom::kEquality) {
        r->checks.push_back(l);
      } else if (!l.negated) {
        r->body.push_back(l.atom);
      } else if (!fluent_[l.atom.predicate]) {
        r->checks.push_back(l);
      }
      // Negated fluent atoms are ignored by the relaxation.
    }
  }

  void BuildRules() {
    for (size_t si = 0; si < schemas_.size(); ++si) {
      Schema& s = schemas_[si];
      const Action& a = d_.actions[s.action];
      Rule act;
      act.schema = static_cast<int>(si);
      act.records_instance = true;
      act.vars = s.vars;
      AddConjunction(s.pre, &act);
      for (EffectSchema& es : s.effects) {
        const Effect& e = a.effects[es.effect];
        bool plain = es.vars.empty() && es.condition.literals.empty();
        if (!e.is_delete && plain) act.heads.push_back(e.atom);
        if (!e.is_delete && !plain) {
          Rule r;
          r.schema = static_cast<int>(si);
          r.vars = s.vars;
          r.vars.insert(r.vars.end(), es.vars.begin(), es.vars.end());
          AddConjunction(s.pre, &r);
          AddConjunction(es.condition, &r);
          r.heads.push_back(e.atom);
          rules_.push_back(std::move(r));
        }
        if (!plain) {
          // Binds the effect variables once the schema's are bound.
          Rule inst;
          inst.schema = static_cast<int>(si);
          inst.vars = es.vars;
          AddConjunction(es.condition, &inst);
          es.instantiation_rule = static_cast<int>(inst_rules_.size());
          inst_rules_.push_back(std::move(inst));
        }
      }
      rules_.push_back(std::move(act));
    }
    triggers_.assign(d_.predicates.size(), {});
    for (size_t r = 0; r < rules_.size(); ++r) {
      for (size_t i = 0; i < rules_[r].body.size(); ++i) {
        triggers_[rules_[r].body[i].predicate].push_back(
            {static_cast<int>(r), static_cast<int>(i)});
      }
    }
  }

  // Binds the atom's variables to `tuple`; false on a clash or a type
  // mismatch (types of the schema in `current_fits_`). Newly bound variables
  // are appended to `bound` when given.
  bool UnifyIn(const Atom& a, const int* tuple, std::vector<int>& b, std::vector<int>* bound) {
    const auto& fits = *current_fits_;
    std::vector<int> local;
    std::vector<int>& newly = bound ? *bound : local;
    size_t mark = newly.size();
    for (size_t i = 0; i < a.args.size(); ++i) {
      const Term& t = a.args[i];
      int o = tuple[i];
      if (!t.is_variable()) {
        if (t.index != o) goto fail;
      } else if (b[t.index] >= 0) {
        if (b[t.index] != o) goto fail;
      } else {
        if (!fits[t.index][o]) goto fail;
        b[t.index] = o;
        newly.push_back(t.index);
      }
    }
    return true;
  fail:
    for (size_t k = mark; k < newly.size(); ++k) b[newly[k]] = -1;
    newly.resize(mark);
    return false;
  }

  int Resolve(const Term& t, const std::vector<int>& b) const {
    return t.is_variable() ? b[t.index] : t.index;
  }

  bool ChecksHold(const Rule& r, const std::vector<int>& b) {
    for (const Literal& l : r.checks) {
      if (l.atom.predicate == Atom::kEquality) {
        bool eq = Resolve(l.atom.args[0], b) == Resolve(l.atom.args[1], b);
        if (eq == l.negated) return false;
      } else {
        tuple_.clear();
        for (const Term& t : l.atom.args) tuple_.push_back(Resolve(t, b));
        bool holds = facts_[l.atom.predicate].Find(tuple_.data()) >= 0;
        if (holds == l.negated) return false;
      }
    }
    return true;
  }

  using Callback = std::function<void(std::vector<int>&)>;

  // Extends `b` to every binding under which the unmatched body atoms are
  // reachable facts (processed ones only when `limited`), then binds the
  // remaining variables by type and applies the checks.
  template <typename F>
  void Match(const Rule& r, std::vector<int>& b, std::vector<char>& done, int remaining,
             bool limited, F&& f) {
    current_fits_ = &fits_[schemas_[r.schema].action];
    MatchRec(r, b, done, remaining, limited, f);
  }

  template <typename F>
  void MatchRec(const Rule& r, std::vector<int>& b, std::vector<char>& done, int remaining,
                bool limited, F& f) {
    if (aborted_) return;
    if (remaining == 0) {
      BindFree(r, b, 0, f);
      return;
    }
    // The atom with the most bound arguments first.
    int best = -1, best_bound = -1;
    for (size_t i = 0; i < r.body.size(); ++i) {
      if (done[i]) continue;
      int nb = 0;
      for (const Term& t : r.body[i].args) nb += !t.is_variable() || b[t.index] >= 0;
      if (nb > best_bound) best = static_cast<int>(i), best_bound = nb;
    }
    const Atom& a = r.body[best];
    const TupleTable& table = facts_[a.predicate];
    int limit = limited ? processed_[a.predicate] : table.size();
    // The shortest index list over the bound positions.
    const std::vector<int>* list = nullptr;
    for (size_t i = 0; i < a.args.size(); ++i) {
      int o = Resolve(a.args[i], b);
      if (o < 0) continue;
      const auto& l = index_[a.predicate][i * num_objects_ + o];
      if (!list || l.size() < list->size()) list = &l;
    }
    done[best] = 1;
    std::vector<int> bound;
    auto visit = [&](int id) {
      if (Tick()) return;
      bound.clear();
      if (!UnifyIn(a, table.Get(id), b, &bound)) return;
      MatchRec(r, b, done, remaining - 1, limited, f);
      for (int v : bound) b[v] = -1;
    };
    if (list) {
      // By index: deriving facts may append to (and reallocate) the list.
      for (size_t k = 0; k < list->size(); ++k) {
        int id = (*list)[k];
        if (id >= limit || aborted_) break;
        visit(id);
      }
    } else {
      for (int id = 0; id < limit && !aborted_; ++id) visit(id);
    }
    done[best] = 0;
  }

  template <typename F>
  void BindFree(const Rule& r, std::vector<int>& b, size_t k, F& f) {
    while (k < r.vars.size() && b[r.vars[k]] >= 0) ++k;
    if (k == r.vars.size()) {
      if (ChecksHold(r, b)) f(b);
      return;
    }
    int v = r.vars[k];
    const Action& a = d_.actions[schemas_[r.schema].action];
    for (int o : TypeObjects(a.variables[v].type)) {
      if (Tick()) break;
      b[v] = o;
      BindFree(r, b, k + 1, f);
      if (aborted_) break;
    }
    b[v] = -1;
  }

  // Counts a unit of join work; every 64K units the termination condition
  // is read. True once grounding must stop.
  bool Tick() {
    if ((++work_ & 0xFFFF) == 0 && stop_.Check()) aborted_ = true;
    return aborted_;
  }

  void Fire(const Rule& r, std::vector<int>& b) {
    if (Tick()) return;
    if (r.records_instance) {
      Schema& s = schemas_[r.schema];
      tuple_.clear();
      for (int v : s.vars) tuple_.push_back(b[v]);
      bool inserted = false;
      s.instances.Insert(tuple_.data(), &inserted);
      if (!inserted) return;
    }
    for (const Atom& h : r.heads) {
      derived_.clear();
      for (const Term& term : h.args) derived_.push_back(Resolve(term, b));
      Derive(h.predicate, derived_.data());
    }
  }

  void Derive(int pred, const int* args) {
    bool inserted = false;
    int id = facts_[pred].Insert(args, &inserted);
    if (!inserted) return;
    const int* t = facts_[pred].Get(id);
    for (size_t i = 0; i < d_.predicates[pred].parameters.size(); ++i) {
      index_[pred][i * num_objects_ + t[i]].push_back(id);
    }
    queue_.push_back({pred, id});
  }

  // ---- building the ground task ----

  int FactId(const Atom& a, const std::vector<int>& b) {
    tuple_.clear();
    for (const Term& t : a.args) tuple_.push_back(Resolve(t, b));
    int id = facts_[a.predicate].Find(tuple_.data());
    return id < 0 ? -1 : fact_base_[a.predicate] + id;
  }

  absl::StatusOr<int64_t> Cost(const Action& a, const std::vector<int>& b, bool* defined) {
    *defined = true;
    if (!p_.minimize_total_cost) return 1;
    double total = 0;
    for (const NumericExpr& x : a.cost) {
      if (x.kind == NumericExpr::Kind::kNumber) {
        total += x.number;
        continue;
      }
      tuple_.clear();
      for (const Term& t : x.args) tuple_.push_back(Resolve(t, b));
      int id = values_[x.function].Find(tuple_.data());
      if (id < 0) {
        *defined = false;
        return 0;
      }
      total += value_of_[x.function][id];
    }
    if (total < 0 || total != std::floor(total) || total > 1e15) {
      return absl::InvalidArgumentError(
          absl::StrCat("action '", a.name, "' has the cost ", total,
                       "; only non-negative integer costs are supported"));
    }
    return static_cast<int64_t>(total);
  }

  // Conditions of a ground conjunction: positive and negative fluent facts.
  // False when a positive fluent atom is unreachable.
  bool GroundLiterals(const Conjunction& c, const std::vector<int>& b, std::vector<int>* pos,
                      std::vector<int>* neg) {
    for (const Literal& l : c.literals) {
      if (l.atom.predicate == Atom::kEquality || !fluent_[l.atom.predicate]) continue;
      int id = FactId(l.atom, b);
      if (!l.negated) {
        if (id < 0) return false;
        pos->push_back(id);
      } else if (id >= 0) {
        neg->push_back(id);
      }
    }
    return true;
  }

  static void SortUnique(std::vector<int>* v) {
    std::sort(v->begin(), v->end());
    v->erase(std::unique(v->begin(), v->end()), v->end());
  }
  static bool Intersects(const std::vector<int>& a, const std::vector<int>& b) {
    for (int x : a) {
      if (std::binary_search(b.begin(), b.end(), x)) return true;
    }
    return false;
  }

  absl::StatusOr<Task> BuildTask() {
    Task task;
    task.domain = &d_;
    task.problem = &p_;
    fact_base_.assign(d_.predicates.size(), 0);
    for (size_t p = 0; p < d_.predicates.size(); ++p) {
      task.stats.reachable_atoms += facts_[p].size();
      if (!fluent_[p]) {
        task.stats.static_atoms += facts_[p].size();
        continue;
      }
      fact_base_[p] = task.num_facts();
      for (int id = 0; id < facts_[p].size(); ++id) {
        const int* t = facts_[p].Get(id);
        task.facts.push_back(
            GroundAtom{static_cast<int>(p), std::vector<int>(t, t + facts_[p].arity())});
      }
    }
    for (const GroundAtom& a : p_.init) {
      if (!fluent_[a.predicate]) continue;
      task.init.push_back(fact_base_[a.predicate] + facts_[a.predicate].Find(a.args.data()));
    }
    SortUnique(&task.init);
    values_.clear();
    for (const Function& f : d_.functions)
      values_.emplace_back(static_cast<int>(f.parameters.size()));
    value_of_.assign(d_.functions.size(), {});
    for (const FunctionValue& v : p_.init_values) {
      bool inserted = false;
      int id = values_[v.function].Insert(v.args.data(), &inserted);
      if (inserted)
        value_of_[v.function].push_back(v.value);
      else
        value_of_[v.function][id] = v.value;
    }

    // After the fixpoint, unreachable fluent atoms are known to be false too.
    final_oracle_ = [this](const Atom& a) -> std::optional<bool> {
      tuple_.clear();
      for (const Term& t : a.args) tuple_.push_back(t.index);
      bool reachable = facts_[a.predicate].Find(tuple_.data()) >= 0;
      if (!fluent_[a.predicate] || !reachable) return reachable;
      return std::nullopt;
    };
    std::vector<int> b;
    for (size_t si = 0; si < schemas_.size(); ++si) {
      Schema& s = schemas_[si];
      const Action& a = d_.actions[s.action];
      for (int inst = 0; inst < s.instances.size(); ++inst) {
        if ((inst & 1023) == 0 && stop_.Check()) {
          return absl::DeadlineExceededError(kStopped);
        }
        b.assign(scope_size_[si], -1);
        const int* t = s.instances.Get(inst);
        for (size_t k = 0; k < s.vars.size(); ++k) b[s.vars[k]] = t[k];
        GroundOperator base;
        base.action = s.action;
        base.args.assign(t, t + a.num_parameters);
        if (!GroundLiterals(s.pre, b, &base.pre_pos, &base.pre_neg)) continue;
        // One operator per disjunct of the complex parts under this binding.
        std::vector<Conjunction> options{Conjunction{}};
        if (!s.complex.empty()) {
          Condition rest;
          rest.kind = Condition::Kind::kAnd;
          rest.children = s.complex;
          BindCondition(&rest, b);
          ROAR_ASSIGN_OR_RETURN(options, ToDnf(rest, a.variables, by_type_, true, final_oracle_));
        }
        for (const Conjunction& option : options) {
          GroundOperator op = base;
          if (!GroundLiterals(option, b, &op.pre_pos, &op.pre_neg)) continue;
          SortUnique(&op.pre_pos);
          SortUnique(&op.pre_neg);
          if (Intersects(op.pre_pos, op.pre_neg)) {
            ++task.stats.pruned_operators;
            continue;
          }
          for (const EffectSchema& es : s.effects) {
            const Effect& e = a.effects[es.effect];
            auto emit = [&](std::vector<int>& bb) {
              GroundConditionalEffect ce;
              if (!GroundLiterals(es.condition, bb, &ce.pre_pos, &ce.pre_neg)) return;
              ce.fact = FactId(e.atom, bb);
              if (ce.fact < 0) return;  // deleting an unreachable fact
              ce.is_delete = e.is_delete;
              SortUnique(&ce.pre_pos);
              SortUnique(&ce.pre_neg);
              // Conditions implied by the precondition are dropped.
              std::erase_if(ce.pre_pos, [&](int f) {
                return std::binary_search(op.pre_pos.begin(), op.pre_pos.end(), f);
              });
              std::erase_if(ce.pre_neg, [&](int f) {
                return std::binary_search(op.pre_neg.begin(), op.pre_neg.end(), f);
              });
              if (Intersects(ce.pre_pos, op.pre_neg) || Intersects(ce.pre_neg, op.pre_pos) ||
                  Intersects(ce.pre_pos, ce.pre_neg)) {
                return;  // never fires
              }
              if (ce.pre_pos.empty() && ce.pre_neg.empty()) {
                (ce.is_delete ? op.del : op.add).push_back(ce.fact);
              } else {
                op.conditional.push_back(std::move(ce));
              }
            };
            if (es.instantiation_rule < 0) {
              if (ChecksOf(es.condition, b)) emit(b);
              continue;
            }
            const Rule& r = inst_rules_[es.instantiation_rule];
            std::vector<char> done(r.body.size(), 0);
            Match(r, b, done, static_cast<int>(r.body.size()), false, emit);
            // A stop inside the match would leave the effects incomplete.
            if (aborted_) return absl::DeadlineExceededError(kStopped);
          }
          SortUnique(&op.add);
          SortUnique(&op.del);
          // Delete-then-add: a fact both deleted and added stays true.
          std::erase_if(op.del,
                        [&](int f) { return std::binary_search(op.add.begin(), op.add.end(), f); });
          bool defined = true;
          ROAR_ASSIGN_OR_RETURN(op.cost, Cost(a, b, &defined));
          if (!defined) {
            ++task.stats.pruned_operators;
            continue;
          }
          task.operators.push_back(std::move(op));
        }
      }
    }
    ROAR_RETURN_IF_ERROR(BuildGoal(&task));
    task.unit_cost =
        std::all_of(task.operators.begin(), task.operators.end(),
                    [&](const GroundOperator& o) { return o.cost == 1 || o.action < 0; });
    if (!task.unit_cost) {
      for (GroundOperator& o : task.operators) {
        if (o.action < 0) o.cost = 0;
      }
    }
    task.stats.operators = static_cast<int64_t>(task.operators.size());
    return task;
  }

  // Equalities and static atoms of a condition under a complete binding.
  bool ChecksOf(const Conjunction& c, const std::vector<int>& b) {
    for (const Literal& l : c.literals) {
      if (l.atom.predicate != Atom::kEquality && fluent_[l.atom.predicate]) continue;
      bool holds;
      if (l.atom.predicate == Atom::kEquality) {
        holds = Resolve(l.atom.args[0], b) == Resolve(l.atom.args[1], b);
      } else {
        tuple_.clear();
        for (const Term& t : l.atom.args) tuple_.push_back(Resolve(t, b));
        holds = facts_[l.atom.predicate].Find(tuple_.data()) >= 0;
      }
      if (holds == l.negated) return false;
    }
    return true;
  }

  absl::Status BuildGoal(Task* task) {
    ROAR_ASSIGN_OR_RETURN(auto dnf,
                          ToDnf(p_.goal, p_.goal_variables, by_type_, true, final_oracle_));
    std::vector<int> none;
    std::vector<std::pair<std::vector<int>, std::vector<int>>> options;
    for (const Conjunction& c : dnf) {
      if (!ChecksOf(c, none)) continue;
      std::vector<int> pos, neg;
      if (!GroundLiterals(c, none, &pos, &neg)) continue;
      SortUnique(&pos);
      SortUnique(&neg);
      if (Intersects(pos, neg)) continue;
      options.push_back({std::move(pos), std::move(neg)});
    }
    if (options.size() == 1) {
      task->goal_pos = std::move(options[0].first);
      task->goal_neg = std::move(options[0].second);
      return absl::OkStatus();
    }
    // No option: an artificial fact nothing adds. Several: an artificial
    // fact that a zero-cost operator per option adds.
    int goal_fact = task->num_facts();
    task->facts.push_back(GroundAtom{-2, {0}});
    task->goal_pos = {goal_fact};
    for (auto& [pos, neg] : options) {
      GroundOperator op;
      op.action = -1;
      op.pre_pos = std::move(pos);
      op.pre_neg = std::move(neg);
      op.add = {goal_fact};
      op.cost = p_.minimize_total_cost ? 0 : 1;
      task->operators.push_back(std::move(op));
    }
    return absl::OkStatus();
  }

  const Domain& d_;
  const Problem& p_;
  const TerminationCondition& stop_;
  int num_objects_;
  std::vector<std::vector<int>> by_type_;
  std::map<TypeSet, std::vector<int>> union_cache_;
  std::vector<bool> fluent_;
  std::vector<TupleTable> facts_;
  std::vector<std::vector<std::vector<int>>> index_;  // [pred][pos * objects + obj]
  std::vector<int> processed_;
  std::vector<std::pair<int, int>> queue_;
  size_t head_ = 0;
  std::vector<Schema> schemas_;
  std::vector<int> scope_size_;                       // per schema
  std::vector<std::vector<std::vector<char>>> fits_;  // [action][var][object]
  const std::vector<std::vector<char>>* current_fits_ = nullptr;
  std::vector<Rule> rules_;
  std::vector<Rule> inst_rules_;
  std::vector<std::vector<std::pair<int, int>>> triggers_;  // [pred] -> (rule, body position)
  std::vector<int> fact_base_;
  std::vector<TupleTable> values_;
  std::vector<std::vector<double>> value_of_;
  std::vector<int> tuple_;
  std::vector<int> derived_;  // the atom a rule derives
  AtomOracle oracle_;         // static atoms, while building the rules
  AtomOracle final_oracle_;   // also unreachable fluent atoms, after the fixpoint
  int64_t work_ = 0;
  bool aborted_ = false;
};

}  // namespace

absl::StatusOr<Task> Ground(const Domain& domain, const Problem& problem,
                            const TerminationCondition& stop) {
  TerminationCondition start;
  ROAR_ASSIGN_OR_RETURN(Task task, Grounder(domain, problem, stop).Run());
  task.stats.seconds = start.ElapsedSeconds();
  return task;
}

std::string Task::FactName(int fact) const {
  const GroundAtom& a = facts[fact];
  if (a.predicate < 0) return "(goal-reached)";
  return GroundAtomToString(*domain, *problem, a);
}

std::string Task::OperatorName(int op) const {
  const GroundOperator& o = operators[op];
  if (o.action < 0) return "(reach-goal)";
  std::string s = "(" + domain->actions[o.action].name;
  for (int x : o.args) s += " " + problem->objects[x].name;
  return s + ")";
}

}  // namespace roar::planner
