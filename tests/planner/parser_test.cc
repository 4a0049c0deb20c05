// Tests of the PDDL reader: the supported subset, name resolution, and
// errors that name file, line and column.
#include "roar/planner/parser.h"

#include "absl/strings/str_cat.h"
#include "test_util.h"

namespace roar::planner {
namespace {

TEST(PddlParser, ReadsEveryDomainAndProblemOfTheTestData) {
  for (const auto& [family, name] :
       std::vector<std::pair<std::string, std::string>>{{"blocksworld", "sussman"},
                                                        {"blocksworld", "4"},
                                                        {"gripper", "4"},
                                                        {"logistics", "2"},
                                                        {"sokoban", "3x3"},
                                                        {"briefcase", "swap"},
                                                        {"roads", "diamond"},
                                                        {"lights", "report"}}) {
    SCOPED_TRACE(family + "-" + name);
    Instance in = LoadInstance(family, name);
    EXPECT_FALSE(in.domain.actions.empty());
    EXPECT_FALSE(in.problem.init.empty());
  }
}

TEST(PddlParser, NamesAreCaseInsensitiveAndStoredLowerCase) {
  // blocksworld-4.pddl writes its domain, objects and sections in upper case.
  Instance in = LoadInstance("blocksworld", "4");
  EXPECT_EQ(in.problem.domain_name, "blocksworld");
  EXPECT_EQ(in.problem.FindObject("a"), 0);
  EXPECT_EQ(in.problem.objects[3].name, "d");
}

TEST(PddlParser, TypeHierarchiesResolveWithImplicitParents) {
  Instance in = LoadInstance("logistics", "2");
  const Domain& d = in.domain;
  int truck = d.FindType("truck"), vehicle = d.FindType("vehicle"), physobj = d.FindType("physobj");
  int airport = d.FindType("airport"), place = d.FindType("place"), city = d.FindType("city");
  ASSERT_GE(truck, 0);
  EXPECT_TRUE(d.IsSubtype(truck, vehicle));
  EXPECT_TRUE(d.IsSubtype(truck, physobj));
  EXPECT_TRUE(d.IsSubtype(truck, 0));
  EXPECT_TRUE(d.IsSubtype(airport, place));
  EXPECT_FALSE(d.IsSubtype(airport, city));
  EXPECT_FALSE(d.IsSubtype(vehicle, truck));
}

TEST(PddlParser, ConstantsEitherQuantifiersAndZeroParameterActions) {
  Instance in = LoadInstance("lights", "report");
  const Domain& d = in.domain;
  EXPECT_EQ(d.FindConstant("hall"), 0);
  EXPECT_EQ(in.problem.FindObject("hall"), 0);  // constants come first
  const Predicate& p = d.predicates[d.FindPredicate("in")];
  EXPECT_EQ(p.parameters[0].type.size(), 2u);  // (either lamp fan)
  const Action& power = d.actions[d.FindAction("switch-power")];
  EXPECT_EQ(power.num_parameters, 0);
  const Action& report = d.actions[d.FindAction("report")];
  EXPECT_EQ(report.num_parameters, 1);
  EXPECT_EQ(report.variables.size(), 3u);  // ?r, then ?d (forall) and ?l (exists)
  EXPECT_EQ(ConditionToString(d, nullptr, report.precondition, &report.variables),
            "(and (at ?r) (forall (?d) (imply (in ?d ?r) (on ?d))) (exists (?l) (in ?l ?r)))");
}

TEST(PddlParser, ConditionalEffectsAreFlattenedWithTheirVariables) {
  Instance in = LoadInstance("briefcase", "swap");
  const Action& move = in.domain.actions[in.domain.FindAction("move")];
  ASSERT_EQ(move.effects.size(), 4u);
  EXPECT_TRUE(move.effects[0].variables.empty());
  EXPECT_EQ(move.effects[2].variables.size(), 1u);
  EXPECT_EQ(move.effects[2].condition.kind, Condition::Kind::kAtom);
  EXPECT_FALSE(move.effects[2].is_delete);
  EXPECT_TRUE(move.effects[3].is_delete);
}

TEST(PddlParser, ActionCostsAndMetric) {
  Instance in = LoadInstance("roads", "diamond");
  const Action& drive = in.domain.actions[0];
  ASSERT_EQ(drive.cost.size(), 1u);
  EXPECT_EQ(drive.cost[0].kind, NumericExpr::Kind::kFunction);
  EXPECT_TRUE(in.problem.minimize_total_cost);
  EXPECT_EQ(in.problem.init_values.size(), 5u);
}

// A malformed input and where its error must point.
struct BadInput {
  const char* what;
  const char* domain;   // parsed as bad.pddl
  const char* problem;  // parsed as bad-p.pddl against the (good) domain, when set
  const char* location;
  const char* message;
};

void PrintTo(const BadInput& b, std::ostream* os) { *os << b.what; }

constexpr const char* kGoodDomain =
    "(define (domain d)\n"
    "  (:requirements :strips :typing)\n"
    "  (:types block)\n"
    "  (:predicates (on ?x ?y - block) (clear ?x - block))\n"
    "  (:action a :parameters (?x - block) :precondition (clear ?x) :effect (not (clear ?x))))\n";

class PddlParserErrors : public ::testing::TestWithParam<BadInput> {};

TEST_P(PddlParserErrors, NameFileLineColumnAndWhatWasExpected) {
  const BadInput& b = GetParam();
  absl::Status st;
  if (b.problem == nullptr) {
    st = ParseDomain(b.domain, "bad.pddl").status();
  } else {
    auto d = ParseDomain(kGoodDomain, "good.pddl");
    ROAR_ASSERT_OK(d);
    st = ParseProblem(b.problem, "bad-p.pddl", *d).status();
  }
  ASSERT_FALSE(st.ok()) << b.what;
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  std::string text(st.message());
  EXPECT_EQ(text.rfind(b.location, 0), 0u) << text;
  EXPECT_NE(text.find(b.message), std::string::npos) << text;
}

INSTANTIATE_TEST_SUITE_P(
    Malformed, PddlParserErrors,
    ::testing::Values(
        BadInput{"unclosed", "(define (domain d)\n  (:predicates (p))\n", nullptr,
                 "bad.pddl:1:1:", "expected ')' closing this '(', found the end"},
        BadInput{"stray paren", "(define (domain d))\n)\n", nullptr,
                 "bad.pddl:2:1:", "expected the end of the file"},
        BadInput{"not define", "(domain d)", nullptr, "bad.pddl:1:2:", "expected '(define'"},
        BadInput{"undefined predicate",
                 "(define (domain d)\n (:predicates (p ?x))\n (:action a :parameters (?x)\n"
                 "   :precondition (q ?x) :effect (p ?x)))",
                 nullptr, "bad.pddl:4:19:", "undefined predicate 'q'"},
        BadInput{"arity mismatch",
                 "(define (domain d)\n (:predicates (p ?x))\n (:action a :parameters (?x ?y)\n"
                 "   :precondition (p ?x ?y) :effect (p ?x)))",
                 nullptr, "bad.pddl:4:19:", "predicate 'p' takes 1 argument, found 2"},
        BadInput{"undefined type", "(define (domain d)\n (:types a)\n (:predicates (p ?x - b)))",
                 nullptr, "bad.pddl:3:23:", "undefined type 'b'"},
        BadInput{"undefined variable",
                 "(define (domain d)\n (:predicates (p ?x))\n (:action a :parameters (?x)\n"
                 "   :precondition (p ?y) :effect (p ?x)))",
                 nullptr, "bad.pddl:4:21:", "undefined variable '?y'"},
        BadInput{"undefined constant",
                 "(define (domain d)\n (:predicates (p ?x))\n (:action a :parameters ()\n"
                 "   :effect (p k)))",
                 nullptr, "bad.pddl:4:15:", "undefined constant 'k'"},
        BadInput{"bad section", "(define (domain d)\n (:predicate (p)))", nullptr,
                 "bad.pddl:2:3:", "expected ':requirements', ':types'"},
        BadInput{"unknown requirement",
                 "(define (domain d)\n (:requirements :strips\n   :foo-bar)\n (:predicates (p)))",
                 nullptr, "bad.pddl:3:4:", "unknown requirement ':foo-bar' (supported: :strips"},
        BadInput{"requirement not a keyword",
                 "(define (domain d)\n (:requirements strips)\n (:predicates (p)))", nullptr,
                 "bad.pddl:2:17:", "expected a requirement ':name', found 'strips'"},
        BadInput{"unknown requirement in problem", nullptr,
                 "(define (problem p) (:domain d)\n (:requirements :typing :Made-Up)\n"
                 " (:objects b1 - block)\n (:init (clear b1))\n (:goal (clear b1)))",
                 "bad-p.pddl:2:25:", "unknown requirement ':made-up'"},
        BadInput{"missing type after dash", "(define (domain d)\n (:types a -))", nullptr,
                 "bad.pddl:2:13:", "expected a type after '-'"},
        BadInput{"effect in precondition",
                 "(define (domain d)\n (:predicates (p))\n (:action a :parameters ()\n"
                 "   :precondition (when (p) (p)) :effect (p)))",
                 nullptr, "bad.pddl:4:19:", "found 'when' (an effect)"},
        BadInput{"undefined object in init", nullptr,
                 "(define (problem p) (:domain d)\n (:objects b1 - block)\n"
                 " (:init (clear b2))\n (:goal (clear b1)))",
                 "bad-p.pddl:3:16:", "undefined object 'b2'"},
        BadInput{"undefined predicate in goal", nullptr,
                 "(define (problem p) (:domain d)\n (:objects b1 - block)\n"
                 " (:init (clear b1))\n (:goal (and (clear b1)\n        (holding b1))))",
                 "bad-p.pddl:5:10:", "undefined predicate 'holding'"},
        BadInput{"arity in init", nullptr,
                 "(define (problem p) (:domain d)\n (:objects b1 - block)\n"
                 " (:init (on b1))\n (:goal (clear b1)))",
                 "bad-p.pddl:3:10:", "predicate 'on' takes 2 arguments, found 1"},
        BadInput{"missing goal", nullptr,
                 "(define (problem p) (:domain d)\n (:objects b1 - block)\n (:init (clear b1)))",
                 "bad-p.pddl:3:20:", "expected a '(:goal ...)' section, found ')'"},
        BadInput{
            "undefined object type", nullptr,
            "(define (problem p) (:domain d)\n (:objects b1 - brick)\n (:init)\n (:goal (and)))",
            "bad-p.pddl:2:17:", "undefined type 'brick'"}),
    [](const ::testing::TestParamInfo<BadInput>& info) {
      std::string n = info.param.what;
      for (char& c : n) {
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      }
      return n;
    });

TEST(PddlParser, UnsupportedConstructsAreUnimplementedErrorsWithALocation) {
  auto st =
      ParseDomain("(define (domain d)\n (:predicates (p))\n (:durative-action a :parameters ()))",
                  "t.pddl")
          .status();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnimplemented);
  EXPECT_EQ(std::string(st.message()).rfind("t.pddl:3:3:", 0), 0u) << st;
  st = ParseDomain(
           "(define (domain d)\n (:predicates (p))\n (:functions (fuel))\n"
           " (:action a :parameters () :effect (decrease (fuel) 1)))",
           "t.pddl")
           .status();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnimplemented) << st;
}

TEST(PddlParser, UnsupportedRequirementsAreUnimplementedErrorsNamingThemAndTheirLine) {
  for (const char* req :
       {":fluents", ":numeric-fluents", ":durative-actions", ":derived-predicates",
        ":timed-initial-literals", ":preferences", ":constraints", ":object-fluents"}) {
    SCOPED_TRACE(req);
    std::string domain = absl::StrCat("(define (domain d)\n (:requirements :strips :typing\n  ",
                                      req, ")\n (:predicates (p)))");
    auto st = ParseDomain(domain, "t.pddl").status();
    EXPECT_EQ(st.code(), absl::StatusCode::kUnimplemented) << st;
    EXPECT_EQ(std::string(st.message()),
              absl::StrCat("t.pddl:3:3: the requirement '", req, "' is not supported"));
  }
  auto d = ParseDomain(kGoodDomain, "good.pddl");
  ROAR_ASSERT_OK(d);
  auto st = ParseProblem(
                "(define (problem p) (:domain d)\n (:requirements :strips :NUMERIC-FLUENTS)\n"
                " (:objects b1 - block)\n (:init (clear b1))\n (:goal (clear b1)))",
                "p.pddl", *d)
                .status();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnimplemented) << st;
  EXPECT_EQ(std::string(st.message()),
            "p.pddl:2:25: the requirement ':numeric-fluents' is not supported");
}

TEST(PddlParser, EverySupportedRequirementIsAcceptedAndRecorded) {
  auto d = ParseDomain(
      "(define (domain d)\n (:requirements :strips :typing :negative-preconditions\n"
      "  :disjunctive-preconditions :equality :existential-preconditions\n"
      "  :universal-preconditions :quantified-preconditions :conditional-effects :ADL\n"
      "  :action-costs)\n (:predicates (p)))",
      "t.pddl");
  ROAR_ASSERT_OK(d);
  EXPECT_EQ(d->requirements.size(), 11u);
  EXPECT_TRUE(d->HasRequirement(":adl"));
  EXPECT_TRUE(d->HasRequirement(":action-costs"));
  ROAR_ASSERT_OK(
      ParseProblem("(define (problem p) (:domain d)\n (:requirements :strips :adl)\n"
                   " (:init (p))\n (:goal (p)))",
                   "p.pddl", *d));
}

TEST(PddlParser, MissingFilesAreNotFound) {
  EXPECT_EQ(LoadDomain("/nonexistent/domain.pddl").status().code(), absl::StatusCode::kNotFound);
}

TEST(PddlParser, ObjectsMayRepeatDomainConstants) {
  auto d = ParseDomain("(define (domain d) (:types t) (:constants k - t) (:predicates (p ?x - t)))",
                       "d.pddl");
  ROAR_ASSERT_OK(d);
  auto p = ParseProblem(
      "(define (problem q) (:domain d) (:objects k j - t) (:init (p k))"
      " (:goal (p j)))",
      "q.pddl", *d);
  ROAR_ASSERT_OK(p);
  EXPECT_EQ(p->objects.size(), 2u);
  EXPECT_EQ(p->FindObject("j"), 1);
}

}  // namespace
}  // namespace roar::planner
