// The behaviour every registered learner promises, as a value-parameterised
// GoogleTest suite; each learner's test instantiates it with its name.
#pragma once

#include <gtest/gtest.h>

#include "planted.h"
#include "roar/learners/learner.h"
#include "roar_testing_core.h"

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

// CheckParams applies Fit's rule: what one refuses the other refuses with the
// same message (a range or the choices), and what one takes the other takes.
TEST_P(LearnerContract, CheckParamsRefusesWhatFitRefuses) {
  const auto p = testing::MakePlanted(2, 10, 4, 0.1);
  std::vector<Params> bad = {{{"absent_weight", "nan"}},   {{"absent_weight", "-0.5"}},
                             {{"absent_weight", "abc"}},   {{"calibration", "magic"}},
                             {{"no_such_parameter", "1"}}, {{"feature_weight", ""}}};
  if (std::string(GetParam()) == "ha") {
    bad.push_back({{"dims", "-5"}});
    bad.push_back({{"dims", "abc"}});
    bad.push_back({{"dims", "2.5"}});
  } else {
    bad.push_back({{"rank", "-5"}});
    bad.push_back({{"rank", "abc"}});
    bad.push_back({{"solver", "dual"}, {"loss", "squared"}});
  }
  for (const Params& params : bad) {
    const std::string shown = params.begin()->first + "=" + params.begin()->second;
    absl::Status checked = learner_->CheckParams(params);
    EXPECT_EQ(checked.code(), absl::StatusCode::kInvalidArgument) << shown << ": " << checked;
    FitOptions options;
    options.params = params;
    auto fitted = learner_->Fit(p.tensor, options);
    ASSERT_FALSE(fitted.ok()) << shown;
    EXPECT_EQ(checked, fitted.status()) << shown;
  }
  EXPECT_NE(learner_->CheckParams({{"absent_weight", "nan"}})
                .message()
                .find("parameter absent_weight=nan: expected a number in [0, 1]"),
            std::string::npos);
  ROAR_EXPECT_OK(learner_->CheckParams({}));
  ROAR_EXPECT_OK(learner_->CheckParams({{"absent_weight", "0.3"}, {"calibration", "train"}}));
}

}  // namespace roar::learners::testing
