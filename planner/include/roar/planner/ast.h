// The lifted PDDL model: domains and problems as the parser reads them
// (names lower-cased, every name resolved to an index), shared by the
// grounder, the plan validator and the substitution code.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace roar::planner {

// Where a construct was read: file name, 1-based line and column.
struct SourceLocation {
  std::string file;
  int line = 0;
  int column = 0;
};

// A type; `object` is index 0 and the root of every hierarchy.
struct Type {
  std::string name;
  // Direct super types (usually one; `object` has none).
  std::vector<int> parents;
};

// A union of types (`(either a b)` or a single type): an object fits if its
// type is one of them or a subtype of one.
using TypeSet = std::vector<int>;

// A typed variable of an action schema, a quantifier or the goal.
struct Variable {
  std::string name;  // with the leading '?'
  TypeSet type;
};

// An argument of an atom: a variable of the enclosing scope or an object.
struct Term {
  enum class Kind { kVariable, kObject };
  Kind kind = Kind::kObject;
  // Index into the scope's variables, or into the object table (domain
  // constants first, then the problem's objects).
  int index = 0;

  static Term Var(int i) { return Term{Kind::kVariable, i}; }
  static Term Obj(int i) { return Term{Kind::kObject, i}; }
  bool is_variable() const { return kind == Kind::kVariable; }
  bool operator==(const Term&) const = default;
};

// A predicate declaration.
struct Predicate {
  std::string name;
  std::vector<Variable> parameters;
};

// A numeric function declaration (only `total-cost` and static functions
// whose values the problem's :init fixes are supported).
struct Function {
  std::string name;
  std::vector<Variable> parameters;
};

// A predicate applied to terms; with `predicate == kEquality` it is `(= a b)`.
struct Atom {
  // The predicate index meaning the built-in equality `=`.
  static constexpr int kEquality = -1;
  int predicate = 0;
  std::vector<Term> args;
  bool operator==(const Atom&) const = default;
};

// A first-order condition (preconditions, effect conditions, goals).
struct Condition {
  enum class Kind { kTrue, kFalse, kAtom, kNot, kAnd, kOr, kImply, kExists, kForall };
  Kind kind = Kind::kTrue;
  Atom atom;                        // kAtom
  std::vector<Condition> children;  // kNot: 1; kAnd/kOr: n; kImply: 2; quantifiers: 1
  std::vector<int> variables;       // kExists/kForall: the bound variables of the scope
  SourceLocation location;
};

// A numeric expression of a cost effect: a number or a function term.
struct NumericExpr {
  enum class Kind { kNumber, kFunction };
  Kind kind = Kind::kNumber;
  double number = 0;
  int function = 0;
  std::vector<Term> args;
};

// One literal effect after flattening `and`, `forall` and `when`: for every
// binding of `variables`, if `condition` holds in the state before the
// action, `atom` is added (or deleted). Deletes apply before adds.
struct Effect {
  std::vector<int> variables;
  Condition condition;  // kTrue when unconditional
  bool is_delete = false;
  Atom atom;
};

// An action schema (planning operator).
struct Action {
  std::string name;
  // The scope: the parameters come first (`num_parameters` of them), then
  // every variable bound by a quantifier in the precondition or the effect.
  std::vector<Variable> variables;
  int num_parameters = 0;
  Condition precondition;
  std::vector<Effect> effects;
  // `(increase (total-cost) X)` terms, summed; empty means no cost effect.
  std::vector<NumericExpr> cost;
  SourceLocation location;
};

// An object or constant.
struct Object {
  std::string name;
  int type = 0;
};

// A PDDL domain.
struct Domain {
  std::string name;
  std::string file;
  std::vector<std::string> requirements;  // as written, e.g. ":typing"
  std::vector<Type> types;                // types[0] is `object`
  std::vector<Object> constants;
  std::vector<Predicate> predicates;
  std::vector<Function> functions;
  std::vector<Action> actions;

  // Index of a type, predicate, function, action or constant by
  // (lower-case) name, or -1.
  int FindType(const std::string& name) const;
  int FindPredicate(const std::string& name) const;
  int FindFunction(const std::string& name) const;
  int FindAction(const std::string& name) const;
  int FindConstant(const std::string& name) const;
  // Whether `type` is `ancestor` or a (transitive) subtype of it.
  bool IsSubtype(int type, int ancestor) const;
  // Whether an object of type `type` fits the union `set`.
  bool Fits(int type, const TypeSet& set) const;
  // Whether `:requirements` lists `req` (e.g. ":action-costs").
  bool HasRequirement(const std::string& req) const;
};

// A ground atom of the problem (no variables).
struct GroundAtom {
  int predicate = 0;
  std::vector<int> args;  // object indices
  bool operator==(const GroundAtom&) const = default;
  auto operator<=>(const GroundAtom&) const = default;
};

// The value of a ground function term in :init, e.g. `(= (road-length a b) 7)`.
struct FunctionValue {
  int function = 0;
  std::vector<int> args;
  double value = 0;
};

// A PDDL problem over a domain.
struct Problem {
  std::string name;
  std::string domain_name;
  std::string file;
  // The domain's constants first (same indices), then the :objects.
  std::vector<Object> objects;
  std::vector<GroundAtom> init;
  std::vector<FunctionValue> init_values;
  // Quantified goals bind variables of this scope.
  std::vector<Variable> goal_variables;
  Condition goal;
  // True when the problem says `(:metric minimize (total-cost))`: plans are
  // then measured by their action costs, otherwise by their length.
  bool minimize_total_cost = false;

  // Index of an object by (lower-case) name, or -1.
  int FindObject(const std::string& name) const;
};

// Writes `(name arg ...)` for an atom; variables print by name from `scope`.
std::string AtomToString(const Domain& domain, const Problem* problem, const Atom& atom,
                         const std::vector<Variable>* scope = nullptr);
// Writes `(name arg ...)` for a ground atom.
std::string GroundAtomToString(const Domain& domain, const Problem& problem,
                               const GroundAtom& atom);
// Writes a condition in PDDL syntax.
std::string ConditionToString(const Domain& domain, const Problem* problem, const Condition& c,
                              const std::vector<Variable>* scope = nullptr);

}  // namespace roar::planner
