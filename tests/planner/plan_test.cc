// Tests of plan steps and the IPC plan format.
#include "roar/planner/plan.h"

#include "test_util.h"

namespace roar::planner {
namespace {

TEST(PddlPlan, FormatsOneStepPerLineWithTheCostComment) {
  std::vector<PlanStep> plan = {{"pick-up", {"a"}}, {"stack", {"a", "b"}}, {"noop", {}}};
  EXPECT_EQ(FormatPlan(plan, 3, true),
            "(pick-up a)\n(stack a b)\n(noop)\n; cost = 3 (unit cost)\n");
  EXPECT_EQ(FormatPlan({}, 0, false), "; cost = 0 (general cost)\n");
}

TEST(PddlPlan, ReadsWhatItWritesAndVALsTimedForm) {
  std::vector<PlanStep> plan = {{"pick-up", {"a"}}, {"stack", {"a", "b"}}};
  auto back = ParsePlan(FormatPlan(plan, 2, true), "p.txt");
  ROAR_ASSERT_OK(back);
  EXPECT_EQ(*back, plan);
  auto timed =
      ParsePlan("; a comment\n\n0.000: (PICK-UP A) [1]\n1.000:   (stack a  b)  [1]\n", "t.txt");
  ROAR_ASSERT_OK(timed);
  EXPECT_EQ(*timed, plan);
}

TEST(PddlPlan, ErrorsNameLineAndColumn) {
  auto st = ParsePlan("(pick-up a)\n  stack a b)\n", "bad.txt").status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(st.message()), "bad.txt:2:3: expected '(' starting a step");
  st = ParsePlan("(pick-up a\n", "bad.txt").status();
  EXPECT_EQ(std::string(st.message()), "bad.txt:1:11: expected ')' closing the step");
  st = ParsePlan("()\n", "bad.txt").status();
  EXPECT_EQ(std::string(st.message()), "bad.txt:1:2: expected an action name, found ')'");
  EXPECT_EQ(LoadPlan("/nonexistent/plan").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace roar::planner
