// Tests of homogeneity analysis ("ha") on tensors with a known answer.
#include <gtest/gtest.h>

#include "learner_contract.h"
#include "roar/learners/evaluation.h"

namespace roar::learners {
namespace {

using testing::LearnerContract;
INSTANTIATE_TEST_SUITE_P(Ha, LearnerContract, ::testing::Values("ha"));

TEST(HomogeneityAnalysis, PlacesAnObjectKnownOnlyByFeaturesNearItsLookalikes) {
  // The banana case: nothing is known about the banana's affordances, only
  // that it is like the cucumber and carrot (edible, long, soft) and not like
  // the knife or the board.
  RelationTensor t;
  for (const char* veg : {"cucumber", "carrot", "zucchini"}) {
    ASSERT_TRUE(t.Add(veg, "cut", "null").ok());
    ASSERT_TRUE(t.Add(veg, "drop", "null").ok());
    ASSERT_TRUE(t.SetFeature(veg, "edible", 1).ok());
    ASSERT_TRUE(t.SetFeature(veg, "sharp", 0).ok());
  }
  for (const char* tool : {"knife", "cleaver", "saw"}) {
    ASSERT_TRUE(t.Add(tool, "cut", "with").ok());
    ASSERT_TRUE(t.Add(tool, "stir", "with").ok());
    ASSERT_TRUE(t.SetFeature(tool, "edible", 0).ok());
    ASSERT_TRUE(t.SetFeature(tool, "sharp", 1).ok());
  }
  ASSERT_TRUE(t.SetFeature("banana", "edible", 1).ok());
  ASSERT_TRUE(t.SetFeature("banana", "sharp", 0).ok());
  FitOptions options;
  options.params = {{"dims", "2"}, {"feature_weight", "3"}};
  auto model = MakeLearner("ha").value()->Fit(t, options);
  ROAR_ASSERT_OK(model);
  auto as_object = (*model)->Predict("banana", "cut", "null");
  auto as_tool = (*model)->Predict("banana", "cut", "with");
  ROAR_ASSERT_OK(as_object);
  ROAR_ASSERT_OK(as_tool);
  EXPECT_GT(as_object->score, as_tool->score);
  EXPECT_EQ((*model)->Predict("mango", "cut", "null").status().code(), absl::StatusCode::kNotFound);
}

TEST(HomogeneityAnalysis, LearnsGraphsFromBothSidesOfEachRelation) {
  // Two rooms; objects of a room are on the room's furniture.
  RelationTensor t(TensorKind::kGraph);
  for (int i = 0; i < 8; ++i) {
    const std::string room = i < 4 ? "kitchen.r" : "bedroom.r";
    const std::string loc = i < 4 ? "counter.l" : "bed.l";
    const std::string obj = "obj" + std::to_string(i) + ".o";
    ASSERT_TRUE(t.Add(obj, "ObjOnLoc", loc).ok());
    if (i % 4 != 0) {
      ASSERT_TRUE(t.Add(obj, "ObjInRoom", room).ok());
    }
  }
  ASSERT_TRUE(t.Add("counter.l", "LocInRoom", "kitchen.r").ok());
  ASSERT_TRUE(t.Add("bed.l", "LocInRoom", "bedroom.r").ok());
  FitOptions options;
  options.params = {{"dims", "4"}};
  auto model = MakeLearner("ha").value()->Fit(t, options);
  ROAR_ASSERT_OK(model);
  auto right = (*model)->Predict("obj0.o", "ObjInRoom", "kitchen.r");
  auto wrong = (*model)->Predict("obj0.o", "ObjInRoom", "bedroom.r");
  ROAR_ASSERT_OK(right);
  ROAR_ASSERT_OK(wrong);
  EXPECT_GT(right->score, wrong->score);
}

}  // namespace
}  // namespace roar::learners
