// Tests of the tensor max-margin learner ("mmr") on tensors with a known answer.
#include <gtest/gtest.h>

#include "learner_contract.h"
#include "roar/learners/evaluation.h"

namespace roar::learners {
namespace {

using testing::LearnerContract;
INSTANTIATE_TEST_SUITE_P(Mmr, LearnerContract, ::testing::Values("mmr"));

class MaxMarginLoss : public ::testing::TestWithParam<const char*> {};

TEST_P(MaxMarginLoss, BothLossesAndLowRankMapsRecoverThePlantedStructure) {
  const auto p = testing::MakePlanted(4, 15, 12, 0.2, 5);
  for (const char* rank : {"256", "6"}) {
    FitOptions options;
    options.threads = 2;
    options.params = {{"loss", GetParam()}, {"rank", rank}};
    auto model = MakeLearner("mmr").value()->Fit(p.tensor, options);
    ROAR_ASSERT_OK(model);
    EXPECT_GT(testing::HeldOutAuc(**model, p), 0.95) << "rank " << rank;
    EXPECT_EQ((*model)->params().at("loss"), GetParam());
  }
}

INSTANTIATE_TEST_SUITE_P(Losses, MaxMarginLoss, ::testing::Values("hinge", "squared"));

TEST(MaxMargin, InfersANovelObjectsAffordancesFromItsFeatures) {
  // The banana case: the banana has no known relation, only properties like
  // the vegetables' (edible, not sharp); the tools are sharp and inedible.
  RelationTensor t;
  for (const char* veg : {"cucumber", "carrot", "zucchini"}) {
    ASSERT_TRUE(t.Add(veg, "cut", "null").ok());
    ASSERT_TRUE(t.Add(veg, "cut", "with", 0.0).ok());
    ASSERT_TRUE(t.SetFeature(veg, "edible", 1).ok());
    ASSERT_TRUE(t.SetFeature(veg, "sharp", 0).ok());
  }
  for (const char* tool : {"knife", "cleaver", "saw"}) {
    ASSERT_TRUE(t.Add(tool, "cut", "with").ok());
    ASSERT_TRUE(t.Add(tool, "cut", "null", 0.0).ok());
    ASSERT_TRUE(t.SetFeature(tool, "edible", 0).ok());
    ASSERT_TRUE(t.SetFeature(tool, "sharp", 1).ok());
  }
  ASSERT_TRUE(t.SetFeature("banana", "edible", 1).ok());
  ASSERT_TRUE(t.SetFeature("banana", "sharp", 0).ok());
  for (const char* loss : {"hinge", "squared"}) {
    FitOptions options;
    options.params = {{"loss", loss}, {"feature_weight", "10"}};
    auto model = MakeLearner("mmr").value()->Fit(t, options);
    ROAR_ASSERT_OK(model);
    // Its decisions rank the two roles (with no known cell of the banana
    // the calibrated probabilities are modest and its confidence is zero).
    const auto& t2 = t;
    const CellKey as_object{t2.objects().Find("banana"), t2.actions().Find("cut"),
                            t2.roles().Find("null")};
    const CellKey as_tool{as_object.object, as_object.action, t2.roles().Find("with")};
    std::vector<CellKey> keys = {as_object, as_tool};
    std::vector<double> d(2);
    (*model)->Decide(keys, d);
    EXPECT_GT(d[0], d[1]) << loss;
    EXPECT_EQ((*model)->Predict("banana", "cut", "null")->confidence, 0.0)
        << "nothing known about the banana bounds its confidence to 0";
  }
}

}  // namespace
}  // namespace roar::learners
