// Tests of the plan validator: valid plans and costs, the first failing
// step and precondition, goal failures, malformed steps, ADL semantics.
#include "roar/planner/validator.h"

#include "test_util.h"

namespace roar::planner {
namespace {

std::vector<PlanStep> Steps(const std::string& text) {
  auto p = ParsePlan(text, "plan.txt");
  EXPECT_TRUE(p.ok()) << p.status();
  return p.ok() ? *p : std::vector<PlanStep>{};
}

constexpr const char* kSussman =
    "(unstack c a)\n(put-down c)\n(pick-up b)\n(stack b c)\n(pick-up a)\n(stack a b)\n";

TEST(PddlValidator, AcceptsAValidPlanAndCountsItsCost) {
  Instance in = LoadInstance("blocksworld", "sussman");
  ValidationResult v = ValidatePlan(in.domain, in.problem, Steps(kSussman));
  EXPECT_TRUE(v.valid) << v.message;
  EXPECT_EQ(v.failed_step, -1);
  EXPECT_EQ(v.cost, 6);
  EXPECT_EQ(v.message, "valid plan: 6 steps, cost 6");
}

TEST(PddlValidator, NamesTheFirstFailingStepAndPrecondition) {
  Instance in = LoadInstance("blocksworld", "sussman");
  ValidationResult v =
      ValidatePlan(in.domain, in.problem, Steps("(unstack c a)\n(put-down c)\n(stack a b)\n"));
  EXPECT_FALSE(v.valid);
  EXPECT_EQ(v.failed_step, 2);
  // (stack a b) needs (clear b) and (holding a); b is clear, a is not held.
  EXPECT_EQ(v.failed_condition, "(holding a)");
  EXPECT_EQ(v.message, "step 3 (stack a b): precondition (holding a) is false");
  EXPECT_EQ(v.cost, 2);
}

TEST(PddlValidator, ReportsAMissedGoal) {
  Instance in = LoadInstance("blocksworld", "sussman");
  ValidationResult v = ValidatePlan(in.domain, in.problem, Steps("(unstack c a)\n(put-down c)\n"));
  EXPECT_FALSE(v.valid);
  EXPECT_EQ(v.failed_step, -1);
  EXPECT_EQ(v.failed_condition, "(on a b)");
  EXPECT_EQ(v.message, "the goal is not reached: (on a b) is false");
}

TEST(PddlValidator, MalformedStepsAreFailuresOfThatStep) {
  Instance in = LoadInstance("logistics", "2");
  auto check = [&](const std::string& plan, int step, const std::string& why) {
    ValidationResult v = ValidatePlan(in.domain, in.problem, Steps(plan));
    EXPECT_FALSE(v.valid);
    EXPECT_EQ(v.failed_step, step);
    EXPECT_NE(v.message.find(why), std::string::npos) << v.message;
  };
  check("(teleport p1 l2)", 0, "unknown action 'teleport'");
  check("(load-truck p1 t1)", 0, "takes 3 arguments, the step has 2");
  check("(load-truck p1 t9 l1)", 0, "unknown object 't9'");
  check("(load-truck p1 plane l1)", 0, "object 'plane' does not fit the type of ?truck");
  check("(load-truck p1 t1 l1)\n(drive-truck t1 l1 l2 c1)", 1, "precondition (in-city l2 c1)");
}

TEST(PddlValidator, NegativePreconditionsAndNegativeGoals) {
  Instance in = LoadInstance("sokoban", "3x3");
  ValidationResult v =
      ValidatePlan(in.domain, in.problem, Steps("(move c11 c12 right)\n(move c12 c22 down)\n"));
  EXPECT_EQ(v.failed_step, 1);
  EXPECT_EQ(v.failed_condition, "(not (box c22))");
  v = ValidatePlan(in.domain, in.problem,
                   Steps("(move c11 c21 down)\n(move c21 c31 down)\n(move c31 c32 right)\n"
                         "(push c32 c22 c12 up)\n"));
  EXPECT_TRUE(v.valid) << v.message;
  v = ValidatePlan(in.domain, in.problem,
                   Steps("(move c11 c21 down)\n(move c21 c31 down)\n(move c31 c32 right)\n"
                         "(push c32 c22 c12 up)\n(move c22 c21 left)\n(move c21 c11 up)\n"
                         "(push c11 c12 c13 right)\n"));
  EXPECT_FALSE(v.valid);
  EXPECT_EQ(v.failed_condition, "(box c12)");
}

TEST(PddlValidator, ConditionalEffectsMoveWhatIsInTheBriefcase) {
  Instance in = LoadInstance("briefcase", "swap");
  const std::string good =
      "(put-in dictionary home)\n(move home office)\n(take-out dictionary)\n"
      "(put-in paycheck office)\n(move office home)\n";
  EXPECT_TRUE(ValidatePlan(in.domain, in.problem, Steps(good)).valid);
  // Without taking the dictionary out, it travels back home.
  ValidationResult v =
      ValidatePlan(in.domain, in.problem,
                   Steps("(put-in dictionary home)\n(move home office)\n(put-in paycheck office)\n"
                         "(move office home)\n"));
  EXPECT_FALSE(v.valid);
  EXPECT_EQ(v.failed_condition, "(at dictionary office)");
  // (not (= ?m ?l)): moving to where the briefcase is fails.
  v = ValidatePlan(in.domain, in.problem, Steps("(move home home)"));
  EXPECT_EQ(v.failed_condition, "(not (= home home))");
}

TEST(PddlValidator, ActionCostsFromFunctions) {
  Instance in = LoadInstance("roads", "diamond");
  ValidationResult v = ValidatePlan(in.domain, in.problem, Steps("(drive a b)\n(drive b d)\n"));
  EXPECT_TRUE(v.valid);
  EXPECT_EQ(v.cost, 6);
  v = ValidatePlan(in.domain, in.problem, Steps("(drive a c)\n(drive c d)\n"));
  EXPECT_EQ(v.cost, 4);
  in.problem.init_values.pop_back();  // (= (total-cost) 0)
  in.problem.init_values.pop_back();  // (= (road-length c d) 2)
  v = ValidatePlan(in.domain, in.problem, Steps("(drive a c)\n(drive c d)\n"));
  EXPECT_FALSE(v.valid);
  EXPECT_EQ(v.failed_condition, "(road-length c d)");
}

TEST(PddlValidator, QuantifiedPreconditionsNameThePartThatFails) {
  Instance in = LoadInstance("lights", "report");
  ValidationResult v =
      ValidatePlan(in.domain, in.problem, Steps("(go hall r1)\n(go r1 r2)\n(report r2)\n"));
  EXPECT_EQ(v.failed_step, 2);
  EXPECT_EQ(v.failed_condition, "(forall (?d) (imply (in ?d r2) (on ?d)))");
  v = ValidatePlan(in.domain, in.problem,
                   Steps("(switch-power)\n(go hall r1)\n(go r1 r2)\n(turn-on l1 r2)\n"
                         "(turn-on f1 r2)\n(report r2)\n(go-home r2)\n"));
  EXPECT_TRUE(v.valid) << v.message;
  // The door r1-r2 is declared one way only; `or` lets it be used both ways.
  v = ValidatePlan(in.domain, in.problem, Steps("(go hall r1)\n(go r1 r2)\n(go r2 r1)\n"));
  EXPECT_EQ(v.failed_step, -1);
}

}  // namespace
}  // namespace roar::planner
