// Tests of the substitution helpers on a small cutting domain in the style
// of the paper's salad scenario: affordance facts added before grounding,
// objects replaced in problems and plans, what a plan needs of an object.
#include "roar/planner/problem_edit.h"

#include "roar/planner/planner.h"
#include "roar/planner/validator.h"
#include "test_util.h"

namespace roar::planner {
namespace {

constexpr const char* kCutting =
    "(define (domain cutting)\n"
    "  (:requirements :strips :typing :negative-preconditions)\n"
    "  (:types thing hand)\n"
    "  (:predicates (cutobj ?o - thing) (cutwith ?t - thing) (cuton ?s - thing)\n"
    "               (on ?o ?s - thing) (cut ?o - thing) (free ?h - hand) (holding ?h - hand ?o - "
    "thing))\n"
    "  (:action cut\n"
    "    :parameters (?obj ?with ?on - thing)\n"
    "    :precondition (and (cutobj ?obj) (cutwith ?with) (cuton ?on) (on ?obj ?on)\n"
    "                       (not (cut ?obj)))\n"
    "    :effect (cut ?obj)))\n";

constexpr const char* kSalad =
    "(define (problem salad) (:domain cutting)\n"
    "  (:objects cucumber knife board - thing)\n"
    "  (:init (cutobj cucumber) (cutwith knife) (cuton board) (on cucumber board))\n"
    "  (:goal (cut cucumber)))\n";

class ProblemEdit : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = ParseDomain(kCutting, "cutting.pddl");
    ROAR_ASSERT_OK(d);
    domain_ = std::move(*d);
    auto p = ParseProblem(kSalad, "salad.pddl", domain_);
    ROAR_ASSERT_OK(p);
    problem_ = std::move(*p);
  }
  std::vector<PlanStep> Plan() {
    auto r = Solve(domain_, problem_);
    EXPECT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->status, SearchStatus::kSolved);
    return r->plan;
  }
  Domain domain_;
  Problem problem_;
};

TEST_F(ProblemEdit, ObjectsOfAPlanAndWhatItRequiresOfThem) {
  std::vector<PlanStep> plan = Plan();
  ASSERT_EQ(plan, (std::vector<PlanStep>{{"cut", {"cucumber", "knife", "board"}}}));
  EXPECT_EQ(ObjectsInPlan(plan), (std::vector<std::string>{"board", "cucumber", "knife"}));
  auto knife = RequirementsOf(domain_, plan, "knife");
  ASSERT_EQ(knife.size(), 1u);
  EXPECT_EQ(knife[0].step, 0);
  EXPECT_EQ(knife[0].parameter, "?with");
  EXPECT_EQ(knife[0].predicate, "cutwith");
  EXPECT_EQ(knife[0].args, (std::vector<std::string>{"knife"}));
  auto cucumber = RequirementsOf(domain_, plan, "cucumber");
  ASSERT_EQ(cucumber.size(), 3u);
  EXPECT_EQ(cucumber[1].predicate, "on");
  EXPECT_EQ(cucumber[1].args, (std::vector<std::string>{"cucumber", "board"}));
  EXPECT_TRUE(cucumber[2].negated);  // (not (cut ?obj))
}

TEST_F(ProblemEdit, ParameterPredicatesOfAnOperator) {
  auto uses = ParameterPredicates(domain_, "cut");
  ROAR_ASSERT_OK(uses);
  ASSERT_EQ(uses->size(), 3u);
  ASSERT_EQ((*uses)[1].size(), 1u);
  EXPECT_EQ((*uses)[1][0].predicate, "cutwith");
  ASSERT_EQ((*uses)[2].size(), 2u);
  EXPECT_EQ((*uses)[2][1].predicate, "on");
  EXPECT_EQ((*uses)[2][1].position, 1);
  EXPECT_EQ(ParameterPredicates(domain_, "stir").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ProblemEdit, SubstitutingAnObjectInThePlanNeedsItsAffordanceFact) {
  std::vector<PlanStep> plan = Plan();
  // The knife is missing; a cleaver is in the scene.
  ROAR_ASSERT_OK(AddObject(domain_, &problem_, "cleaver", "thing"));
  EXPECT_EQ(ReplaceObject(&plan, "knife", "cleaver"), 1);
  ValidationResult v = ValidatePlan(domain_, problem_, plan);
  EXPECT_FALSE(v.valid);
  EXPECT_EQ(v.failed_condition, "(cutwith cleaver)");
  // The affordance fact (from the ROAR server) makes the updated plan valid.
  ROAR_ASSERT_OK(AddInitialAtom(domain_, &problem_, "cutwith", {"cleaver"}));
  v = ValidatePlan(domain_, problem_, plan);
  EXPECT_TRUE(v.valid) << v.message;
}

TEST_F(ProblemEdit, ReplacingAnObjectInTheProblem) {
  // Renaming: the new name was not declared.
  ROAR_ASSERT_OK(ReplaceObject(domain_, &problem_, "board", "plate"));
  EXPECT_EQ(problem_.FindObject("board"), -1);
  EXPECT_EQ(Plan(), (std::vector<PlanStep>{{"cut", {"cucumber", "knife", "plate"}}}));
  // Redirecting to a declared object: every mention moves.
  ROAR_ASSERT_OK(AddObject(domain_, &problem_, "cleaver", "thing"));
  ROAR_ASSERT_OK(ReplaceObject(domain_, &problem_, "knife", "cleaver"));
  EXPECT_EQ(Plan(), (std::vector<PlanStep>{{"cut", {"cucumber", "cleaver", "plate"}}}));
  EXPECT_EQ(ReplaceObject(domain_, &problem_, "spoon", "fork").code(), absl::StatusCode::kNotFound);
}

TEST_F(ProblemEdit, ErrorsOfTheEdits) {
  EXPECT_EQ(AddInitialAtom(domain_, &problem_, "stirwith", {"knife"}).code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(AddInitialAtom(domain_, &problem_, "on", {"knife"}).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(AddInitialAtom(domain_, &problem_, "cutwith", {"spoon"}).code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(AddObject(domain_, &problem_, "spoon", "tool").code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(AddObject(domain_, &problem_, "knife", "hand").code(),
            absl::StatusCode::kAlreadyExists);
  ROAR_EXPECT_OK(AddObject(domain_, &problem_, "knife", "thing"));
  // Adding a present atom changes nothing.
  size_t n = problem_.init.size();
  ROAR_ASSERT_OK(AddInitialAtom(domain_, &problem_, "cutwith", {"knife"}));
  EXPECT_EQ(problem_.init.size(), n);
}

}  // namespace
}  // namespace roar::planner
