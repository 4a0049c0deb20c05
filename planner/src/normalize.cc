// Disjunctive normal form with quantifier expansion.
#include "normalize.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"

namespace roar::planner {
namespace {

using Dnf = std::vector<Conjunction>;
using K = Condition::Kind;

void Substitute(Condition* c, int var, int object) {
  if (c->kind == K::kAtom) {
    for (Term& t : c->atom.args) {
      if (t.is_variable() && t.index == var) t = Term::Obj(object);
    }
  }
  for (Condition& ch : c->children) Substitute(&ch, var, object);
}

class DnfBuilder {
 public:
  DnfBuilder(const std::vector<Variable>& scope, const std::vector<std::vector<int>>& by_type,
             bool expand_exists, const AtomOracle& oracle, size_t max_terms)
      : scope_(scope),
        by_type_(by_type),
        expand_exists_(expand_exists),
        oracle_(oracle),
        max_terms_(max_terms) {}

  absl::StatusOr<Dnf> Build(const Condition& c, bool positive) {
    switch (c.kind) {
      case K::kTrue:
        return positive ? Dnf{Conjunction{}} : Dnf{};
      case K::kFalse:
        return positive ? Dnf{} : Dnf{Conjunction{}};
      case K::kAtom: {
        bool ground = std::none_of(c.atom.args.begin(), c.atom.args.end(),
                                   [](const Term& t) { return t.is_variable(); });
        if (ground && c.atom.predicate == Atom::kEquality) {
          bool holds = c.atom.args[0] == c.atom.args[1];
          return holds == positive ? Dnf{Conjunction{}} : Dnf{};
        }
        if (ground && oracle_) {
          if (std::optional<bool> holds = oracle_(c.atom)) {
            return *holds == positive ? Dnf{Conjunction{}} : Dnf{};
          }
        }
        return Dnf{Conjunction{{}, {Literal{!positive, c.atom}}}};
      }
      case K::kNot:
        return Build(c.children[0], !positive);
      case K::kAnd:
      case K::kOr: {
        bool conjunctive = (c.kind == K::kAnd) == positive;
        Dnf acc = conjunctive ? Dnf{Conjunction{}} : Dnf{};
        for (const Condition& ch : c.children) {
          ROAR_ASSIGN_OR_RETURN(Dnf d, Build(ch, positive));
          if (conjunctive) {
            ROAR_ASSIGN_OR_RETURN(acc, Cross(acc, d));
          } else {
            ROAR_RETURN_IF_ERROR(Append(&acc, std::move(d)));
          }
        }
        return acc;
      }
      case K::kImply: {
        // a -> b is (not a) or b.
        ROAR_ASSIGN_OR_RETURN(Dnf a, Build(c.children[0], !positive));
        ROAR_ASSIGN_OR_RETURN(Dnf b, Build(c.children[1], positive));
        if (positive) {
          ROAR_RETURN_IF_ERROR(Append(&a, std::move(b)));
          return a;
        }
        return Cross(a, b);
      }
      case K::kExists:
      case K::kForall: {
        bool existential = (c.kind == K::kExists) == positive;
        if (existential && !expand_exists_) {
          ROAR_ASSIGN_OR_RETURN(Dnf d, Build(c.children[0], positive));
          for (Conjunction& conj : d) {
            conj.variables.insert(conj.variables.end(), c.variables.begin(), c.variables.end());
          }
          return d;
        }
        // Expand over every binding of the variables.
        std::vector<Condition> instances{c.children[0]};
        for (int v : c.variables) {
          std::vector<int> objects = ObjectsOf(by_type_, scope_[v].type);
          std::vector<Condition> next;
          for (const Condition& inst : instances) {
            for (int o : objects) {
              next.push_back(inst);
              Substitute(&next.back(), v, o);
            }
            if (next.size() > max_terms_) return TooBig();
          }
          instances = std::move(next);
        }
        Dnf acc = existential ? Dnf{} : Dnf{Conjunction{}};
        for (const Condition& inst : instances) {
          ROAR_ASSIGN_OR_RETURN(Dnf d, Build(inst, positive));
          if (existential) {
            ROAR_RETURN_IF_ERROR(Append(&acc, std::move(d)));
          } else {
            ROAR_ASSIGN_OR_RETURN(acc, Cross(acc, d));
          }
        }
        return acc;
      }
    }
    return Dnf{};
  }

 private:
  absl::Status TooBig() const {
    return absl::ResourceExhaustedError(absl::StrCat("a condition expands to more than ",
                                                     max_terms_,
                                                     " conjunctions in disjunctive normal form"));
  }
  absl::Status Append(Dnf* acc, Dnf d) {
    for (Conjunction& c : d) acc->push_back(std::move(c));
    if (acc->size() > max_terms_) return TooBig();
    return absl::OkStatus();
  }
  absl::StatusOr<Dnf> Cross(Dnf& a, const Dnf& b) {
    if (a.size() * b.size() > max_terms_) return TooBig();
    if (a.size() == 1 && b.size() == 1) {
      // The common case (a conjunction grows): append in place.
      Conjunction& c = a[0];
      c.variables.insert(c.variables.end(), b[0].variables.begin(), b[0].variables.end());
      c.literals.insert(c.literals.end(), b[0].literals.begin(), b[0].literals.end());
      return std::move(a);
    }
    Dnf out;
    out.reserve(a.size() * b.size());
    for (const Conjunction& x : a) {
      for (const Conjunction& y : b) {
        Conjunction c = x;
        c.variables.insert(c.variables.end(), y.variables.begin(), y.variables.end());
        c.literals.insert(c.literals.end(), y.literals.begin(), y.literals.end());
        out.push_back(std::move(c));
      }
    }
    return out;
  }
  const std::vector<Variable>& scope_;
  const std::vector<std::vector<int>>& by_type_;
  bool expand_exists_;
  const AtomOracle& oracle_;
  size_t max_terms_;
};

}  // namespace

std::vector<std::vector<int>> ObjectsByType(const Domain& domain, const Problem& problem) {
  std::vector<std::vector<int>> out(domain.types.size());
  for (size_t o = 0; o < problem.objects.size(); ++o) {
    for (size_t t = 0; t < domain.types.size(); ++t) {
      if (domain.IsSubtype(problem.objects[o].type, static_cast<int>(t))) {
        out[t].push_back(static_cast<int>(o));
      }
    }
  }
  return out;
}

std::vector<int> ObjectsOf(const std::vector<std::vector<int>>& by_type, const TypeSet& set) {
  if (set.size() == 1) return by_type[set[0]];
  std::vector<int> out;
  for (int t : set) out.insert(out.end(), by_type[t].begin(), by_type[t].end());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

absl::StatusOr<std::vector<Conjunction>> ToDnf(const Condition& c,
                                               const std::vector<Variable>& scope,
                                               const std::vector<std::vector<int>>& by_type,
                                               bool expand_exists, const AtomOracle& oracle,
                                               size_t max_terms) {
  ROAR_ASSIGN_OR_RETURN(
      std::vector<Conjunction> dnf,
      DnfBuilder(scope, by_type, expand_exists, oracle, max_terms).Build(c, true));
  // Drop duplicate literals and contradictory conjunctions (an atom and its
  // negation), then conjunctions that contain another one (the smaller one
  // is weaker, so it already covers them).
  auto key = [](const Literal& l) {
    std::vector<int> k{l.atom.predicate};
    for (const Term& t : l.atom.args) k.push_back(t.is_variable() ? -1 - t.index : t.index);
    k.push_back(l.negated ? 1 : 0);  // last, so that l and (not l) sort side by side
    return k;
  };
  std::vector<std::vector<std::vector<int>>> keys;
  std::vector<Conjunction> consistent;
  for (Conjunction& conj : dnf) {
    std::vector<std::pair<std::vector<int>, size_t>> ks;
    for (size_t i = 0; i < conj.literals.size(); ++i) ks.push_back({key(conj.literals[i]), i});
    std::sort(ks.begin(), ks.end());
    std::vector<std::vector<int>> unique;
    std::vector<Literal> kept;
    bool contradictory = false;
    for (size_t i = 0; i < ks.size(); ++i) {
      if (i > 0 && ks[i].first == ks[i - 1].first) continue;
      if (i > 0 && std::equal(ks[i].first.begin(), ks[i].first.end() - 1, ks[i - 1].first.begin(),
                              ks[i - 1].first.end() - 1)) {
        contradictory = true;
        break;
      }
      unique.push_back(std::move(ks[i].first));
      kept.push_back(std::move(conj.literals[ks[i].second]));
    }
    if (contradictory) continue;
    conj.literals = std::move(kept);
    keys.push_back(std::move(unique));
    consistent.push_back(std::move(conj));
  }
  dnf = std::move(consistent);
  if (dnf.size() < 2 || dnf.size() > 2000) return dnf;
  std::vector<bool> drop(dnf.size(), false);
  for (size_t i = 0; i < dnf.size(); ++i) {
    for (size_t j = 0; j < dnf.size() && !drop[i]; ++j) {
      if (i == j || drop[j] || !dnf[j].variables.empty() || !dnf[i].variables.empty()) continue;
      bool subset = std::includes(keys[i].begin(), keys[i].end(), keys[j].begin(), keys[j].end());
      // Equal conjunctions: keep the first.
      if (subset && (keys[i].size() > keys[j].size() || j < i)) drop[i] = true;
    }
  }
  std::vector<Conjunction> out;
  for (size_t i = 0; i < dnf.size(); ++i) {
    if (!drop[i]) out.push_back(std::move(dnf[i]));
  }
  return out;
}

}  // namespace roar::planner
