// Tests of the learner registry and the model file format.
#include "roar/learners/learner.h"

#include <gtest/gtest.h>

#include "planted.h"
#include "roar_testing_core.h"

namespace roar::learners {
namespace {

TEST(Registry, BothLearnersResolveByName) {
  const auto names = LearnerNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "ha"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "mmr"), names.end());
  for (const char* name : {"ha", "mmr"}) {
    auto l = MakeLearner(name);
    ROAR_ASSERT_OK(l);
    EXPECT_EQ((*l)->name(), name);
    EXPECT_FALSE((*l)->ParamHelp().empty());
    EXPECT_FALSE((*l)->ParamGrid(RelationTensor()).empty());
  }
}

TEST(Registry, AnUnknownLearnerIsNotFoundAndTheKnownOnesAreNamed) {
  auto l = MakeLearner("svd++");
  ASSERT_FALSE(l.ok());
  EXPECT_EQ(l.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(l.status().message().find("ha, mmr"), std::string::npos) << l.status();
}

TEST(ModelFile, RejectsBytesThatAreNotAModel) {
  EXPECT_EQ(LoadModel("hello").status().code(), absl::StatusCode::kInvalidArgument);
  auto model = MakeLearner("ha").value()->Fit(testing::MakePlanted().tensor, FitOptions{});
  ROAR_ASSERT_OK(model);
  const std::string bytes = (*model)->Serialize();
  for (size_t cut : {bytes.size() - 1, bytes.size() / 2, size_t{12}}) {
    EXPECT_EQ(LoadModel(bytes.substr(0, cut)).status().code(), absl::StatusCode::kInvalidArgument)
        << cut;
  }
  EXPECT_EQ(LoadModelFile("/nonexistent/model.bin").status().code(), absl::StatusCode::kNotFound);
}

TEST(ModelFile, SavesAndLoadsAFile) {
  const auto p = testing::MakePlanted();
  auto model = MakeLearner("mmr").value()->Fit(p.tensor, FitOptions{});
  ROAR_ASSERT_OK(model);
  ::roar::testing::TempDir dir;
  const std::string path = (dir.path() / "model.bin").string();
  ROAR_ASSERT_OK((*model)->Save(path));
  auto loaded = LoadModelFile(path);
  ROAR_ASSERT_OK(loaded);
  auto a = (*model)->Predict("obj0", "act0", "role0");
  auto b = (*loaded)->Predict("obj0", "act0", "role0");
  ROAR_ASSERT_OK(a);
  ROAR_ASSERT_OK(b);
  EXPECT_DOUBLE_EQ(a->score, b->score);
  EXPECT_DOUBLE_EQ(a->confidence, b->confidence);
  EXPECT_EQ((*loaded)->Predict("obj0", "fly", "role0").status().code(),
            absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace roar::learners
