// PDDL reader: a tokenizer into located s-expressions, then an interpreter
// for domains and problems that resolves every name.
#include "roar/planner/parser.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string_view>

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"

namespace roar::planner {
namespace {

// A located s-expression: an atom (symbol, variable or number) or a list.
struct SExpr {
  bool is_list = false;
  std::string text;  // atoms, lower case
  std::vector<SExpr> items;
  int line = 0, column = 0;          // of the atom or the '('
  int end_line = 0, end_column = 0;  // of the ')'
};

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string Describe(const SExpr& e) {
  if (!e.is_list) return absl::StrCat("'", e.text, "'");
  if (e.items.empty()) return "'()'";
  if (!e.items[0].is_list) return absl::StrCat("'(", e.items[0].text, " ...)'");
  return "a list";
}

class Reader {
 public:
  Reader(std::string_view text, std::string file) : text_(text), file_(std::move(file)) {}

  absl::StatusOr<SExpr> ReadTop() {
    SkipSpace();
    if (pos_ >= text_.size()) return Err(line_, column_, "expected '(define ...', found the end");
    SExpr top;
    ROAR_RETURN_IF_ERROR(Read(&top, 0));
    SkipSpace();
    if (pos_ < text_.size()) {
      return Err(line_, column_, "expected the end of the file after the definition, found more");
    }
    return top;
  }

 private:
  absl::Status Err(int line, int col, const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(file_, ":", line, ":", col, ": ", what));
  }
  void Advance() {
    if (text_[pos_] == '\n') {
      ++line_;
      column_ = 1;
    } else {
      ++column_;
    }
    ++pos_;
  }
  void SkipSpace() {
    while (pos_ < text_.size()) {
      char c = text_[pos_];
      if (c == ';') {
        while (pos_ < text_.size() && text_[pos_] != '\n') Advance();
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        Advance();
      } else {
        break;
      }
    }
  }
  absl::Status Read(SExpr* out, int depth) {
    if (depth > 10000) return Err(line_, column_, "nesting too deep");
    out->line = line_;
    out->column = column_;
    char c = text_[pos_];
    if (c == ')') return Err(line_, column_, "expected an atom or '(', found ')'");
    if (c == '(') {
      out->is_list = true;
      Advance();
      for (;;) {
        SkipSpace();
        if (pos_ >= text_.size()) {
          return Err(out->line, out->column, "expected ')' closing this '(', found the end");
        }
        if (text_[pos_] == ')') {
          out->end_line = line_;
          out->end_column = column_;
          Advance();
          return absl::OkStatus();
        }
        out->items.emplace_back();
        ROAR_RETURN_IF_ERROR(Read(&out->items.back(), depth + 1));
      }
    }
    size_t start = pos_;
    while (pos_ < text_.size()) {
      char d = text_[pos_];
      if (d == '(' || d == ')' || d == ';' || std::isspace(static_cast<unsigned char>(d))) break;
      Advance();
    }
    out->text = Lower(text_.substr(start, pos_ - start));
    out->end_line = line_;
    out->end_column = column_;
    return absl::OkStatus();
  }

  std::string_view text_;
  std::string file_;
  size_t pos_ = 0;
  int line_ = 1, column_ = 1;
};

// Shared by the domain and problem interpreters: located errors, typed lists,
// conditions.
class Interpreter {
 public:
  explicit Interpreter(std::string file) : file_(std::move(file)) {}

 protected:
  absl::Status Err(const SExpr& at, const std::string& what) const {
    return absl::InvalidArgumentError(
        absl::StrCat(file_, ":", at.line, ":", at.column, ": ", what));
  }
  absl::Status Expected(const SExpr& at, const std::string& what) const {
    return Err(at, absl::StrCat("expected ", what, ", found ", Describe(at)));
  }
  // An error at the closing parenthesis of `list` (something is missing).
  absl::Status ExpectedAtEnd(const SExpr& list, const std::string& what) const {
    return absl::InvalidArgumentError(absl::StrCat(file_, ":", list.end_line, ":", list.end_column,
                                                   ": expected ", what, ", found ')'"));
  }
  absl::Status Unsupported(const SExpr& at, const std::string& what) const {
    return absl::UnimplementedError(
        absl::StrCat(file_, ":", at.line, ":", at.column, ": ", what, " is not supported"));
  }
  // Checks the entries of a `(:requirements ...)` section: each must be a
  // requirement the planner implements. Ones PDDL defines that it does not
  // implement are UNIMPLEMENTED, names PDDL does not know INVALID_ARGUMENT;
  // both name the requirement, the file and its line and column.
  absl::Status CheckRequirements(const SExpr& s, std::vector<std::string>* out) const {
    static constexpr std::string_view kSupported[] = {
        ":strips",
        ":typing",
        ":negative-preconditions",
        ":disjunctive-preconditions",
        ":equality",
        ":existential-preconditions",
        ":universal-preconditions",
        ":quantified-preconditions",
        ":conditional-effects",
        ":adl",
        ":action-costs",
    };
    // Defined by PDDL 1.2-3.1 (or by the probabilistic and multi-agent
    // variants), but not implemented here.
    static constexpr std::string_view kUnsupported[] = {
        ":numeric-fluents",
        ":fluents",
        ":object-fluents",
        ":durative-actions",
        ":duration-inequalities",
        ":continuous-effects",
        ":derived-predicates",
        ":timed-initial-literals",
        ":preferences",
        ":constraints",
        ":domain-axioms",
        ":safety-constraints",
        ":expression-evaluation",
        ":open-world",
        ":true-negation",
        ":ucpop",
        ":time",
        ":non-deterministic",
        ":probabilistic-effects",
        ":rewards",
        ":multi-agent",
        ":unfactored-privacy",
        ":factored-privacy",
    };
    auto listed = [](const auto& names, const std::string& r) {
      return std::find(std::begin(names), std::end(names), r) != std::end(names);
    };
    for (size_t k = 1; k < s.items.size(); ++k) {
      const SExpr& e = s.items[k];
      if (e.is_list || e.text.size() < 2 || e.text[0] != ':') {
        return Expected(e, "a requirement ':name'");
      }
      if (listed(kUnsupported, e.text)) {
        return Unsupported(e, absl::StrCat("the requirement '", e.text, "'"));
      }
      if (!listed(kSupported, e.text)) {
        std::string known;
        for (std::string_view r : kSupported) (known += known.empty() ? "" : " ") += r;
        return Err(e, absl::StrCat("unknown requirement '", e.text, "' (supported: ", known, ")"));
      }
      if (out) out->push_back(e.text);
    }
    return absl::OkStatus();
  }
  static bool IsKeyword(const SExpr& e, std::string_view kw) { return !e.is_list && e.text == kw; }
  static bool IsName(const SExpr& e) {
    return !e.is_list && !e.text.empty() && e.text[0] != '?' && e.text[0] != ':' && e.text != "-";
  }
  static bool IsVariable(const SExpr& e) {
    return !e.is_list && e.text.size() > 1 && e.text[0] == '?';
  }

  absl::StatusOr<TypeSet> ResolveType(const SExpr& e) const {
    TypeSet set;
    if (e.is_list) {
      if (e.items.empty() || !IsKeyword(e.items[0], "either")) {
        return Expected(e, "a type name or '(either ...)'");
      }
      if (e.items.size() < 2) return ExpectedAtEnd(e, "a type name");
      for (size_t i = 1; i < e.items.size(); ++i) {
        ROAR_ASSIGN_OR_RETURN(TypeSet one, ResolveType(e.items[i]));
        if (e.items[i].is_list) return Expected(e.items[i], "a type name");
        set.insert(set.end(), one.begin(), one.end());
      }
      return set;
    }
    if (!IsName(e)) return Expected(e, "a type name");
    int t = domain_->FindType(e.text);
    if (t < 0) return Err(e, absl::StrCat("undefined type '", e.text, "'"));
    set.push_back(t);
    return set;
  }

  // A typed list `a b - t c - (either u v) d` from items[begin..]: each entry
  // is checked with `is_entry`; untyped entries get `object`.
  template <typename IsEntry>
  absl::StatusOr<std::vector<std::pair<const SExpr*, TypeSet>>> TypedList(
      const SExpr& list, size_t begin, IsEntry is_entry, const std::string& entry_name) const {
    std::vector<std::pair<const SExpr*, TypeSet>> out;
    size_t pending = 0;
    for (size_t i = begin; i < list.items.size(); ++i) {
      const SExpr& e = list.items[i];
      if (IsKeyword(e, "-")) {
        if (i + 1 >= list.items.size()) return ExpectedAtEnd(list, "a type after '-'");
        if (out.size() == pending) return Expected(e, entry_name);
        ROAR_ASSIGN_OR_RETURN(TypeSet t, ResolveType(list.items[i + 1]));
        for (size_t k = pending; k < out.size(); ++k) out[k].second = t;
        pending = out.size();
        ++i;
        continue;
      }
      if (!is_entry(e)) return Expected(e, entry_name);
      out.push_back({&e, TypeSet{0}});
    }
    return out;
  }

  // Parses a variable list `(?x - t ?y)` and appends the variables to
  // `scope`; returns their indices.
  absl::StatusOr<std::vector<int>> VariableList(const SExpr& list, std::vector<Variable>* scope) {
    if (!list.is_list) return Expected(list, "a parameter list '(?x - type ...)'");
    ROAR_ASSIGN_OR_RETURN(auto entries, TypedList(list, 0, IsVariable, "a variable '?name'"));
    std::vector<int> out;
    for (auto& [e, t] : entries) {
      for (int v : out) {
        if ((*scope)[v].name == e->text) {
          return Err(*e, absl::StrCat("variable '", e->text, "' declared twice"));
        }
      }
      out.push_back(static_cast<int>(scope->size()));
      scope->push_back({e->text, t});
    }
    return out;
  }

  int LookupVariable(const std::string& name) const {
    for (auto it = visible_.rbegin(); it != visible_.rend(); ++it) {
      if ((*scope_)[*it].name == name) return *it;
    }
    return -1;
  }

  absl::StatusOr<Term> ParseTerm(const SExpr& e) const {
    if (e.is_list) return Expected(e, "a variable or an object name");
    if (IsVariable(e)) {
      int v = LookupVariable(e.text);
      if (v < 0) return Err(e, absl::StrCat("undefined variable '", e.text, "'"));
      return Term::Var(v);
    }
    if (!IsName(e)) return Expected(e, "a variable or an object name");
    int o = FindObject(e.text);
    if (o < 0) {
      return Err(e,
                 absl::StrCat("undefined ", problem_ ? "object" : "constant", " '", e.text, "'"));
    }
    return Term::Obj(o);
  }

  int FindObject(const std::string& name) const {
    return problem_ ? problem_->FindObject(name) : domain_->FindConstant(name);
  }

  absl::StatusOr<Atom> ParseAtom(const SExpr& e, bool allow_equality) const {
    if (!e.is_list || e.items.empty() || e.items[0].is_list) {
      return Expected(e, "an atom '(predicate arg ...)'");
    }
    const SExpr& head = e.items[0];
    Atom atom;
    size_t arity;
    if (head.text == "=") {
      if (!allow_equality) return Err(head, "expected a predicate, found '=' (equality)");
      atom.predicate = Atom::kEquality;
      arity = 2;
    } else {
      atom.predicate = domain_->FindPredicate(head.text);
      if (atom.predicate < 0)
        return Err(head, absl::StrCat("undefined predicate '", head.text, "'"));
      arity = domain_->predicates[atom.predicate].parameters.size();
    }
    if (e.items.size() - 1 != arity) {
      return Err(head, absl::StrCat("predicate '", head.text, "' takes ", arity, " argument",
                                    arity == 1 ? "" : "s", ", found ", e.items.size() - 1));
    }
    for (size_t i = 1; i < e.items.size(); ++i) {
      ROAR_ASSIGN_OR_RETURN(Term t, ParseTerm(e.items[i]));
      atom.args.push_back(t);
    }
    return atom;
  }

  SourceLocation Loc(const SExpr& e) const { return {file_, e.line, e.column}; }

  // The NAME of `(define (KIND NAME) ...)`; `other` is the kind a wrong file has.
  absl::StatusOr<std::string> DefinitionName(const SExpr& top, const std::string& kind,
                                             const std::string& other) const {
    if (!top.is_list || top.items.empty() || !IsKeyword(top.items[0], "define")) {
      return Expected(top.is_list && !top.items.empty() ? top.items[0] : top, "'(define'");
    }
    const std::string want = "'(" + kind + " NAME)'";
    if (top.items.size() < 2) return ExpectedAtEnd(top, want);
    const SExpr& head = top.items[1];
    if (!head.is_list || head.items.size() != 2 || !IsKeyword(head.items[0], kind) ||
        !IsName(head.items[1])) {
      if (head.is_list && !head.items.empty() && IsKeyword(head.items[0], other)) {
        return Err(head, "expected " + want + ", found a " + other + " definition");
      }
      return Expected(head, want);
    }
    return head.items[1].text;
  }

  absl::StatusOr<Condition> ParseCondition(const SExpr& e) {
    Condition c;
    c.location = Loc(e);
    if (!e.is_list) return Expected(e, "a condition '(...)'");
    if (e.items.empty()) {
      c.kind = Condition::Kind::kTrue;
      return c;
    }
    const SExpr& head = e.items[0];
    if (head.is_list) return Expected(head, "a predicate or a connective");
    const std::string& op = head.text;
    if (op == "and" || op == "or") {
      c.kind = op == "and" ? Condition::Kind::kAnd : Condition::Kind::kOr;
      for (size_t i = 1; i < e.items.size(); ++i) {
        ROAR_ASSIGN_OR_RETURN(Condition child, ParseCondition(e.items[i]));
        c.children.push_back(std::move(child));
      }
      return c;
    }
    if (op == "not" || op == "imply") {
      size_t n = op == "not" ? 1 : 2;
      if (e.items.size() < n + 1) return ExpectedAtEnd(e, "a condition");
      if (e.items.size() > n + 1) return Expected(e.items[n + 1], "')'");
      c.kind = op == "not" ? Condition::Kind::kNot : Condition::Kind::kImply;
      for (size_t i = 1; i <= n; ++i) {
        ROAR_ASSIGN_OR_RETURN(Condition child, ParseCondition(e.items[i]));
        c.children.push_back(std::move(child));
      }
      return c;
    }
    if (op == "exists" || op == "forall") {
      if (e.items.size() < 2) return ExpectedAtEnd(e, "a variable list");
      if (e.items.size() < 3) return ExpectedAtEnd(e, "a condition");
      if (e.items.size() > 3) return Expected(e.items[3], "')'");
      c.kind = op == "exists" ? Condition::Kind::kExists : Condition::Kind::kForall;
      ROAR_ASSIGN_OR_RETURN(c.variables, VariableList(e.items[1], scope_));
      size_t mark = visible_.size();
      visible_.insert(visible_.end(), c.variables.begin(), c.variables.end());
      auto body = ParseCondition(e.items[2]);
      visible_.resize(mark);
      if (!body.ok()) return body.status();
      c.children.push_back(std::move(*body));
      return c;
    }
    if (op == "when" || op == "increase" || op == "decrease" || op == "assign") {
      return Err(head, absl::StrCat("expected a condition, found '", op, "' (an effect)"));
    }
    if (op == "<" || op == ">" || op == "<=" || op == ">=") {
      return Unsupported(head, "a numeric comparison");
    }
    c.kind = Condition::Kind::kAtom;
    ROAR_ASSIGN_OR_RETURN(c.atom, ParseAtom(e, /*allow_equality=*/true));
    return c;
  }

  std::string file_;
  const Domain* domain_ = nullptr;
  const Problem* problem_ = nullptr;
  std::vector<Variable>* scope_ = nullptr;
  std::vector<int> visible_;  // variables in scope, innermost last
};

class DomainInterpreter : public Interpreter {
 public:
  explicit DomainInterpreter(std::string file) : Interpreter(std::move(file)) {
    domain_ = &d_;
    d_.file = file_;
  }

  absl::StatusOr<Domain> Run(const SExpr& top) {
    ROAR_ASSIGN_OR_RETURN(d_.name, DefinitionName(top, "domain", "problem"));
    d_.types.push_back({"object", {}});
    for (size_t i = 2; i < top.items.size(); ++i) {
      const SExpr& s = top.items[i];
      if (!s.is_list || s.items.empty() || s.items[0].is_list) {
        return Expected(s, "a section '(:keyword ...)'");
      }
      const std::string& kw = s.items[0].text;
      if (kw == ":requirements") {
        ROAR_RETURN_IF_ERROR(CheckRequirements(s, &d_.requirements));
      } else if (kw == ":types") {
        ROAR_RETURN_IF_ERROR(Types(s));
      } else if (kw == ":constants") {
        ROAR_ASSIGN_OR_RETURN(auto entries, TypedList(s, 1, IsName, "a constant name"));
        for (auto& [e, t] : entries) {
          if (t.size() != 1) return Err(*e, "a constant needs a single type, not 'either'");
          if (d_.FindConstant(e->text) >= 0) continue;  // repeated: keep the first
          d_.constants.push_back({e->text, t[0]});
        }
      } else if (kw == ":predicates") {
        for (size_t k = 1; k < s.items.size(); ++k) ROAR_RETURN_IF_ERROR(PredicateDecl(s.items[k]));
      } else if (kw == ":functions") {
        ROAR_RETURN_IF_ERROR(Functions(s));
      } else if (kw == ":action") {
        ROAR_RETURN_IF_ERROR(ActionDecl(s));
      } else if (kw == ":derived") {
        return Unsupported(s.items[0], "':derived' (derived predicates)");
      } else if (kw == ":durative-action") {
        return Unsupported(s.items[0], "':durative-action' (temporal planning)");
      } else {
        return Expected(s.items[0],
                        "':requirements', ':types', ':constants', ':predicates', ':functions' or "
                        "':action'");
      }
    }
    return std::move(d_);
  }

 private:
  absl::Status Types(const SExpr& s) {
    // Parent names may be used before (or without) their own declaration.
    size_t pending_begin = pending_.size();
    for (size_t i = 1; i < s.items.size(); ++i) {
      const SExpr& e = s.items[i];
      if (IsKeyword(e, "-")) {
        if (i + 1 >= s.items.size()) return ExpectedAtEnd(s, "a type after '-'");
        const SExpr& p = s.items[i + 1];
        if (!IsName(p)) {
          if (p.is_list) return Unsupported(p, "'either' as a super type");
          return Expected(p, "a type name");
        }
        int parent = TypeIndex(p.text);
        for (size_t k = pending_begin; k < pending_.size(); ++k) {
          int t = pending_[k];
          if (t == 0) return Err(*pending_sexpr_[k], "type 'object' cannot have a super type");
          auto& ps = d_.types[t].parents;
          if (t == parent) return Err(p, absl::StrCat("type '", p.text, "' is its own super type"));
          if (std::find(ps.begin(), ps.end(), parent) == ps.end()) ps.push_back(parent);
        }
        pending_begin = pending_.size();
        ++i;
        continue;
      }
      if (!IsName(e)) return Expected(e, "a type name");
      pending_.push_back(TypeIndex(e.text));
      pending_sexpr_.push_back(&e);
    }
    // Types without a declared parent are subtypes of `object`.
    for (size_t t = 1; t < d_.types.size(); ++t) {
      if (d_.types[t].parents.empty()) d_.types[t].parents.push_back(0);
    }
    // Reject cycles, which would make subtyping meaningless.
    for (size_t t = 1; t < d_.types.size(); ++t) {
      for (int p : d_.types[t].parents) {
        if (p != 0 && d_.IsSubtype(p, static_cast<int>(t))) {
          return Err(s.items[0], absl::StrCat("the type hierarchy has a cycle through '",
                                              d_.types[t].name, "'"));
        }
      }
    }
    return absl::OkStatus();
  }
  int TypeIndex(const std::string& name) {
    int t = d_.FindType(name);
    if (t >= 0) return t;
    d_.types.push_back({name, {}});
    return static_cast<int>(d_.types.size()) - 1;
  }

  absl::Status PredicateDecl(const SExpr& e) {
    if (!e.is_list || e.items.empty() || !IsName(e.items[0])) {
      return Expected(e, "a predicate declaration '(name ?x - type ...)'");
    }
    if (e.items[0].text == "=") return Err(e.items[0], "'=' is built in and cannot be declared");
    if (d_.FindPredicate(e.items[0].text) >= 0) {
      return Err(e.items[0], absl::StrCat("predicate '", e.items[0].text, "' declared twice"));
    }
    Predicate p;
    p.name = e.items[0].text;
    ROAR_ASSIGN_OR_RETURN(auto entries, TypedList(e, 1, IsVariable, "a variable '?name'"));
    for (auto& [v, t] : entries) p.parameters.push_back({v->text, t});
    d_.predicates.push_back(std::move(p));
    return absl::OkStatus();
  }

  absl::Status Functions(const SExpr& s) {
    for (size_t i = 1; i < s.items.size(); ++i) {
      const SExpr& e = s.items[i];
      if (IsKeyword(e, "-")) {
        if (i + 1 >= s.items.size()) return ExpectedAtEnd(s, "'number' after '-'");
        if (!IsKeyword(s.items[i + 1], "number")) {
          return Unsupported(s.items[i + 1], "a function type other than 'number'");
        }
        ++i;
        continue;
      }
      if (!e.is_list || e.items.empty() || !IsName(e.items[0])) {
        return Expected(e, "a function declaration '(name ?x - type ...)'");
      }
      Function f;
      f.name = e.items[0].text;
      if (d_.FindFunction(f.name) >= 0) {
        return Err(e.items[0], absl::StrCat("function '", f.name, "' declared twice"));
      }
      ROAR_ASSIGN_OR_RETURN(auto entries, TypedList(e, 1, IsVariable, "a variable '?name'"));
      for (auto& [v, t] : entries) f.parameters.push_back({v->text, t});
      d_.functions.push_back(std::move(f));
    }
    return absl::OkStatus();
  }

  absl::Status ActionDecl(const SExpr& s) {
    if (s.items.size() < 2) return ExpectedAtEnd(s, "an action name");
    if (!IsName(s.items[1])) return Expected(s.items[1], "an action name");
    Action a;
    a.name = s.items[1].text;
    a.location = Loc(s.items[1]);
    if (d_.FindAction(a.name) >= 0) {
      return Err(s.items[1], absl::StrCat("action '", a.name, "' declared twice"));
    }
    scope_ = &a.variables;
    visible_.clear();
    a.precondition.kind = Condition::Kind::kTrue;
    a.precondition.location = a.location;
    bool seen_params = false;
    for (size_t i = 2; i < s.items.size(); i += 2) {
      const SExpr& key = s.items[i];
      if (key.is_list || key.text.empty() || key.text[0] != ':') {
        return Expected(key, "':parameters', ':precondition' or ':effect'");
      }
      if (i + 1 >= s.items.size())
        return ExpectedAtEnd(s, absl::StrCat("a value for '", key.text, "'"));
      const SExpr& val = s.items[i + 1];
      if (key.text == ":parameters") {
        if (seen_params || a.variables.size() > 0) {
          return Err(key, "':parameters' must come first and only once");
        }
        seen_params = true;
        ROAR_ASSIGN_OR_RETURN(visible_, VariableList(val, &a.variables));
        a.num_parameters = static_cast<int>(a.variables.size());
      } else if (key.text == ":precondition") {
        ROAR_ASSIGN_OR_RETURN(a.precondition, ParseCondition(val));
      } else if (key.text == ":effect") {
        Condition none;
        none.kind = Condition::Kind::kTrue;
        ROAR_RETURN_IF_ERROR(ParseEffect(val, {}, none, &a));
      } else {
        return Expected(key, "':parameters', ':precondition' or ':effect'");
      }
    }
    scope_ = nullptr;
    d_.actions.push_back(std::move(a));
    return absl::OkStatus();
  }

  absl::Status ParseEffect(const SExpr& e, const std::vector<int>& vars, const Condition& cond,
                           Action* a) {
    if (!e.is_list) return Expected(e, "an effect '(...)'");
    if (e.items.empty()) return absl::OkStatus();
    const SExpr& head = e.items[0];
    if (head.is_list) return Expected(head, "a predicate or 'and', 'not', 'forall', 'when'");
    const std::string& op = head.text;
    if (op == "and") {
      for (size_t i = 1; i < e.items.size(); ++i) {
        ROAR_RETURN_IF_ERROR(ParseEffect(e.items[i], vars, cond, a));
      }
      return absl::OkStatus();
    }
    if (op == "forall") {
      if (e.items.size() < 3)
        return ExpectedAtEnd(e, e.items.size() < 2 ? "a variable list" : "an effect");
      if (e.items.size() > 3) return Expected(e.items[3], "')'");
      ROAR_ASSIGN_OR_RETURN(std::vector<int> bound, VariableList(e.items[1], scope_));
      std::vector<int> all = vars;
      all.insert(all.end(), bound.begin(), bound.end());
      size_t mark = visible_.size();
      visible_.insert(visible_.end(), bound.begin(), bound.end());
      absl::Status st = ParseEffect(e.items[2], all, cond, a);
      visible_.resize(mark);
      return st;
    }
    if (op == "when") {
      if (e.items.size() < 3)
        return ExpectedAtEnd(e, e.items.size() < 2 ? "a condition" : "an effect");
      if (e.items.size() > 3) return Expected(e.items[3], "')'");
      ROAR_ASSIGN_OR_RETURN(Condition c, ParseCondition(e.items[1]));
      Condition both;
      if (cond.kind == Condition::Kind::kTrue) {
        both = std::move(c);
      } else {
        both.kind = Condition::Kind::kAnd;
        both.location = c.location;
        both.children = {cond, std::move(c)};
      }
      return ParseEffect(e.items[2], vars, both, a);
    }
    if (op == "increase") {
      if (e.items.size() != 3) return Expected(e, "'(increase (total-cost) VALUE)'");
      const SExpr& target = e.items[1];
      if (!target.is_list || target.items.size() != 1 ||
          !IsKeyword(target.items[0], "total-cost")) {
        return Unsupported(target, "a numeric effect on anything but (total-cost)");
      }
      if (!vars.empty() || cond.kind != Condition::Kind::kTrue) {
        return Unsupported(head, "a conditional or quantified cost effect");
      }
      ROAR_ASSIGN_OR_RETURN(NumericExpr x, ParseNumeric(e.items[2]));
      a->cost.push_back(std::move(x));
      return absl::OkStatus();
    }
    if (op == "decrease" || op == "assign" || op == "scale-up" || op == "scale-down") {
      return Unsupported(head, absl::StrCat("the numeric effect '", op, "'"));
    }
    Effect eff;
    eff.variables = vars;
    eff.condition = cond;
    const SExpr* atom = &e;
    if (op == "not") {
      if (e.items.size() != 2) {
        return e.items.size() < 2 ? ExpectedAtEnd(e, "an atom") : Expected(e.items[2], "')'");
      }
      eff.is_delete = true;
      atom = &e.items[1];
      if (!atom->is_list || atom->items.empty() || atom->items[0].is_list) {
        return Expected(*atom, "an atom '(predicate arg ...)'");
      }
    }
    if (op == "or" || op == "exists" || op == "imply") {
      return Err(head, absl::StrCat("expected an effect, found '", op, "' (a condition)"));
    }
    ROAR_ASSIGN_OR_RETURN(eff.atom, ParseAtom(*atom, /*allow_equality=*/false));
    a->effects.push_back(std::move(eff));
    return absl::OkStatus();
  }

  absl::StatusOr<NumericExpr> ParseNumeric(const SExpr& e) {
    NumericExpr x;
    if (!e.is_list) {
      char* end = nullptr;
      x.number = std::strtod(e.text.c_str(), &end);
      if (e.text.empty() || *end != '\0') return Expected(e, "a number or a function term");
      if (x.number < 0) return Err(e, "action costs must not be negative");
      return x;
    }
    if (e.items.empty() || !IsName(e.items[0])) return Expected(e, "a number or a function term");
    if (e.items[0].text == "+" || e.items[0].text == "*" || e.items[0].text == "-" ||
        e.items[0].text == "/") {
      return Unsupported(e.items[0], "arithmetic in a cost effect");
    }
    x.kind = NumericExpr::Kind::kFunction;
    x.function = d_.FindFunction(e.items[0].text);
    if (x.function < 0)
      return Err(e.items[0], absl::StrCat("undefined function '", e.items[0].text, "'"));
    size_t arity = d_.functions[x.function].parameters.size();
    if (e.items.size() - 1 != arity) {
      return Err(e.items[0], absl::StrCat("function '", e.items[0].text, "' takes ", arity,
                                          " arguments, found ", e.items.size() - 1));
    }
    for (size_t i = 1; i < e.items.size(); ++i) {
      ROAR_ASSIGN_OR_RETURN(Term t, ParseTerm(e.items[i]));
      x.args.push_back(t);
    }
    return x;
  }

  Domain d_;
  std::vector<int> pending_;
  std::vector<const SExpr*> pending_sexpr_;
};

class ProblemInterpreter : public Interpreter {
 public:
  ProblemInterpreter(std::string file, const Domain& domain) : Interpreter(std::move(file)) {
    domain_ = &domain;
    problem_ = &p_;
    p_.file = file_;
    p_.objects = domain.constants;
    p_.goal.kind = Condition::Kind::kTrue;
  }

  absl::StatusOr<Problem> Run(const SExpr& top) {
    ROAR_ASSIGN_OR_RETURN(p_.name, DefinitionName(top, "problem", "domain"));
    bool seen_goal = false;
    for (size_t i = 2; i < top.items.size(); ++i) {
      const SExpr& s = top.items[i];
      if (!s.is_list || s.items.empty() || s.items[0].is_list) {
        return Expected(s, "a section '(:keyword ...)'");
      }
      const std::string& kw = s.items[0].text;
      if (kw == ":domain") {
        if (s.items.size() != 2 || !IsName(s.items[1])) return Expected(s, "'(:domain NAME)'");
        p_.domain_name = s.items[1].text;
      } else if (kw == ":requirements") {
        // Problems may repeat requirements; the domain's count, but the
        // problem's must be ones the planner implements too.
        ROAR_RETURN_IF_ERROR(CheckRequirements(s, nullptr));
      } else if (kw == ":objects") {
        ROAR_ASSIGN_OR_RETURN(auto entries, TypedList(s, 1, IsName, "an object name"));
        for (auto& [e, t] : entries) {
          if (t.size() != 1) return Err(*e, "an object needs a single type, not 'either'");
          if (p_.FindObject(e->text) >= 0) continue;  // also a constant, or repeated
          p_.objects.push_back({e->text, t[0]});
        }
      } else if (kw == ":init") {
        for (size_t k = 1; k < s.items.size(); ++k) ROAR_RETURN_IF_ERROR(InitEntry(s.items[k]));
      } else if (kw == ":goal") {
        if (s.items.size() != 2) {
          return s.items.size() < 2 ? ExpectedAtEnd(s, "a goal condition")
                                    : Expected(s.items[2], "')'");
        }
        scope_ = &p_.goal_variables;
        visible_.clear();
        ROAR_ASSIGN_OR_RETURN(p_.goal, ParseCondition(s.items[1]));
        scope_ = nullptr;
        seen_goal = true;
      } else if (kw == ":metric") {
        if (s.items.size() != 3 || !IsKeyword(s.items[1], "minimize") || !s.items[2].is_list ||
            s.items[2].items.size() != 1 || !IsKeyword(s.items[2].items[0], "total-cost")) {
          return Unsupported(s, "a metric other than '(:metric minimize (total-cost))'");
        }
        p_.minimize_total_cost = true;
      } else {
        return Expected(s.items[0], "':domain', ':objects', ':init', ':goal' or ':metric'");
      }
    }
    if (!seen_goal) return ExpectedAtEnd(top, "a '(:goal ...)' section");
    return std::move(p_);
  }

 private:
  absl::Status InitEntry(const SExpr& e) {
    if (!e.is_list || e.items.empty() || e.items[0].is_list) {
      return Expected(e, "an atom '(predicate object ...)'");
    }
    if (IsKeyword(e.items[0], "=") && e.items.size() == 3 && e.items[1].is_list) {
      const SExpr& f = e.items[1];
      if (f.items.empty() || !IsName(f.items[0])) return Expected(f, "a function term");
      FunctionValue v;
      v.function = domain_->FindFunction(f.items[0].text);
      if (v.function < 0) {
        return Err(f.items[0], absl::StrCat("undefined function '", f.items[0].text, "'"));
      }
      size_t arity = domain_->functions[v.function].parameters.size();
      if (f.items.size() - 1 != arity) {
        return Err(f.items[0], absl::StrCat("function '", f.items[0].text, "' takes ", arity,
                                            " arguments, found ", f.items.size() - 1));
      }
      for (size_t i = 1; i < f.items.size(); ++i) {
        if (!IsName(f.items[i])) return Expected(f.items[i], "an object name");
        int o = p_.FindObject(f.items[i].text);
        if (o < 0) return Err(f.items[i], absl::StrCat("undefined object '", f.items[i].text, "'"));
        v.args.push_back(o);
      }
      const SExpr& n = e.items[2];
      char* end = nullptr;
      if (n.is_list) return Expected(n, "a number");
      v.value = std::strtod(n.text.c_str(), &end);
      if (n.text.empty() || *end != '\0') return Expected(n, "a number");
      p_.init_values.push_back(std::move(v));
      return absl::OkStatus();
    }
    if (IsKeyword(e.items[0], "not"))
      return Err(e.items[0],
                 "expected a positive atom, found 'not' (the initial state is closed-world)");
    ROAR_ASSIGN_OR_RETURN(Atom a, ParseAtom(e, /*allow_equality=*/false));
    GroundAtom g{a.predicate, {}};
    for (const Term& t : a.args) g.args.push_back(t.index);
    p_.init.push_back(std::move(g));
    return absl::OkStatus();
  }

  Problem p_;
};

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open the file"));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

absl::StatusOr<Domain> ParseDomain(std::string_view text, const std::string& file) {
  Reader reader(text, file);
  ROAR_ASSIGN_OR_RETURN(SExpr top, reader.ReadTop());
  return DomainInterpreter(file).Run(top);
}

absl::StatusOr<Problem> ParseProblem(std::string_view text, const std::string& file,
                                     const Domain& domain) {
  Reader reader(text, file);
  ROAR_ASSIGN_OR_RETURN(SExpr top, reader.ReadTop());
  return ProblemInterpreter(file, domain).Run(top);
}

absl::StatusOr<Domain> LoadDomain(const std::string& path) {
  ROAR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseDomain(text, path);
}

absl::StatusOr<Problem> LoadProblem(const std::string& path, const Domain& domain) {
  ROAR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseProblem(text, path, domain);
}

}  // namespace roar::planner
