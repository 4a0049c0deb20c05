// The behaviour every registered learner promises, as a value-parameterised
// GoogleTest suite; each learner's test instantiates it with its name.
#pragma once

#include <gtest/gtest.h>

#include "planted.h"
#include "roar/learners/learner.h"
#include "roar_testing.h"

namespace roar::learners::testing {

class LearnerContract : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    auto l = MakeLearner(GetParam());
    ASSERT_TRUE(l.ok()) << l.status();
    learner_ = std::move(*l);
  }
  std::unique_ptr<Learner> learner_;
};

TEST_P(LearnerContract, RecoversAPlantedLowRankStructure) {
  const auto p = testing::MakePlanted();
  FitOptions options;
  std::vector<double> progress;
  options.progress = [&](double f, std::string_view) { progress.push_back(f); };
  auto model = learner_->Fit(p.tensor, options);
  ROAR_ASSERT_OK(model);
  EXPECT_GT(testing::HeldOutAuc(**model, p), 0.95);
  ASSERT_FALSE(progress.empty());
  EXPECT_DOUBLE_EQ(progress.back(), 1.0);
  // Withheld true cells are predicted to hold, with a confidence.
  std::vector<Prediction> held(p.held_true.size()), wrong(p.held_false.size());
  (*model)->Predict(p.held_true, held);
  (*model)->Predict(p.held_false, wrong);
  double held_score = 0, wrong_score = 0;
  for (const auto& h : held) held_score += h.score / held.size();
  for (const auto& w : wrong) wrong_score += w.score / wrong.size();
  EXPECT_GT(held_score, wrong_score + 0.2);
  for (const auto& h : held) {
    EXPECT_GE(h.score, 0.0);
    EXPECT_LE(h.score, 1.0);
    EXPECT_GE(h.confidence, 0.0);
    EXPECT_LE(h.confidence, 1.0);
  }
}

TEST_P(LearnerContract, TopMissingListsAnObjectsWithheldCellsFirst) {
  const auto p = testing::MakePlanted(3, 40, 9, 0.15);
  auto model = learner_->Fit(p.tensor, FitOptions{});
  ROAR_ASSERT_OK(model);
  const CellKey target = p.held_true.front();
  const std::string object = p.tensor.objects().Name(target.object);
  auto top = (*model)->TopMissing(object, 3, 0.0);
  ROAR_ASSERT_OK(top);
  ASSERT_FALSE(top->empty());
  for (const ScoredCell& c : *top) {
    const int32_t a = p.tensor.actions().Find(c.action);
    EXPECT_EQ(a % 3, target.object / 40) << c.action;  // an action of its own group
    EXPECT_FALSE((*model)->IsKnown({target.object, a, p.tensor.roles().Find(c.role)}));
    EXPECT_GE(c.prediction.score, 0.5);
  }
  EXPECT_EQ((*model)->TopMissing("no-such-object", 3, 0.0).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_P(LearnerContract, SavedModelsScoreTheSame) {
  const auto p = testing::MakePlanted();
  auto model = learner_->Fit(p.tensor, FitOptions{});
  ROAR_ASSERT_OK(model);
  testing::ExpectRoundTrip(**model, p);
}

TEST_P(LearnerContract, BadInputIsAClearStatus) { testing::ExpectBadInputStatuses(*learner_); }

}  // namespace roar::learners::testing
