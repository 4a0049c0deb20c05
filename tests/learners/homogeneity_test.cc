// Tests of homogeneity analysis ("ha") on tensors with a known answer.
#include <gtest/gtest.h>

#include <random>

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

TEST(HomogeneityAnalysis, SparseSolverMatchesTheDenseSvdOnAProblemTooLargeForTheGramMatrix) {
  // 600 objects in five groups of different sizes (distinct singular
  // values), 320 columns, each group holding its own columns, 5 % of the
  // labels flipped: both sides of the indicator matrix exceed the size at
  // which the Gram matrix is formed, so the sparse solver runs Lanczos on
  // the implicit operator.
  RelationTensor t;
  std::mt19937_64 rng(5);
  std::bernoulli_distribution observed(0.3), flip(0.05);
  const int sizes[] = {60, 90, 120, 150, 180};
  int object = 0;
  for (int g = 0; g < 5; ++g) {
    for (int i = 0; i < sizes[g]; ++i, ++object) {
      for (int a = 0; a < 40; ++a) {
        for (int r = 0; r < 8; ++r) {
          if (!observed(rng)) continue;
          const bool holds = (a % 5 == g) != flip(rng);
          ASSERT_TRUE(t.Add("o" + std::to_string(object), "a" + std::to_string(a),
                            "r" + std::to_string(r), holds ? 1.0 : 0.0)
                          .ok());
        }
      }
    }
  }
  std::vector<CellKey> cells;
  for (int32_t o = 0; o < t.objects().size(); o += 7) {
    for (int32_t a = 0; a < t.actions().size(); ++a) cells.push_back({o, a, 3});
  }
  auto decide = [&](const char* solver) {
    FitOptions options;
    options.threads = 2;
    options.params = {{"dims", "5"}, {"solver", solver}, {"calibration", "train"}};
    auto model = MakeLearner("ha").value()->Fit(t, options);
    EXPECT_TRUE(model.ok()) << model.status();
    std::vector<double> d(cells.size());
    if (model.ok()) (*model)->Decide(cells, d);
    return d;
  };
  const std::vector<double> sparse = decide("sparse"), dense = decide("dense");
  double scale = 0, diff = 0;
  for (size_t i = 0; i < cells.size(); ++i) {
    scale = std::max(scale, std::abs(dense[i]));
    diff = std::max(diff, std::abs(sparse[i] - dense[i]));
  }
  ASSERT_GT(scale, 0);
  EXPECT_LT(diff, 1e-4 * scale);
}

}  // namespace
}  // namespace roar::learners
