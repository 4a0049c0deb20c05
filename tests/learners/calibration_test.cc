// Calibration: the figures on known answers, the held-out sample's weights,
// the base rate's formula, and what a user relies on — a tiny positive-only
// table gives modest probabilities, and calibrated probabilities on planted
// data match how often cells hold.
#include "roar/learners/calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "planted.h"
#include "roar/learners/evaluation.h"
#include "roar/learners/learner.h"

namespace roar::learners {
namespace {

TEST(Calibration, FiguresOnAKnownExample) {
  const std::vector<double> p = {0.9, 0.9, 0.1, 0.1};
  const std::vector<double> y = {1, 0, 0, 0};
  const std::vector<double> w = {1, 1, 1, 1};
  CalibrationReport r = MeasureCalibration(p, y, w);
  const double ll = -(std::log(0.9) + std::log(0.1) + 2 * std::log(0.9)) / 4;
  EXPECT_NEAR(r.log_loss, ll, 1e-12);
  EXPECT_NEAR(r.brier, (0.01 + 0.81 + 0.01 + 0.01) / 4, 1e-12);
  // Bin [0.9, 1): mean 0.9, rate 0.5; bin [0.1, 0.2): mean 0.1, rate 0.
  EXPECT_NEAR(r.ece, 0.5 * 0.4 + 0.5 * 0.1, 1e-12);
  ASSERT_EQ(r.bins.size(), 10u);
  EXPECT_EQ(r.bins[9].count, 2u);
  EXPECT_NEAR(r.bins[9].observed_rate, 0.5, 1e-12);
  EXPECT_EQ(r.bins[1].count, 2u);
  EXPECT_DOUBLE_EQ(r.positive_weight, 1.0);
  EXPECT_DOUBLE_EQ(r.negative_weight, 3.0);
}

TEST(Calibration, WeightsCountAsRepeatedCells) {
  CalibrationReport weighted = MeasureCalibration(std::vector<double>{0.3, 0.8},
                                                  std::vector<double>{0, 1},
                                                  std::vector<double>{3, 1});
  CalibrationReport repeated = MeasureCalibration(std::vector<double>{0.3, 0.3, 0.3, 0.8},
                                                  std::vector<double>{0, 0, 0, 1},
                                                  std::vector<double>{1, 1, 1, 1});
  EXPECT_NEAR(weighted.log_loss, repeated.log_loss, 1e-12);
  EXPECT_NEAR(weighted.brier, repeated.brier, 1e-12);
  EXPECT_NEAR(weighted.ece, repeated.ece, 1e-12);
  EXPECT_TRUE(std::isnan(MeasureCalibration({}, {}, {}).log_loss));
}

RelationTensor Small() {
  RelationTensor t;
  for (const char* o : {"a", "b", "c", "d"}) t.AddObject(o);
  EXPECT_TRUE(t.Add("a", "cut", "null", 1.0).ok());
  EXPECT_TRUE(t.Add("b", "cut", "null", 1.0).ok());
  EXPECT_TRUE(t.Add("c", "cut", "null", 0.0, 2.0).ok());
  EXPECT_TRUE(t.Add("a", "stir", "with", 1.0).ok());
  return t;
}

TEST(Calibration, TheUnobservedSampleStandsForEveryUnobservedCell) {
  RelationTensor t = Small();
  // Two columns x four objects = 8 cells, 4 known: 4 unobserved.
  std::vector<char> held = {1, 0, 1, 0};
  HeldOutCells h = SampleHeldOut(t, held, 2, 7);
  EXPECT_EQ(h.known, 2u);
  EXPECT_EQ(h.known_positive, 1u);
  EXPECT_EQ(h.known_negative, 1u);
  EXPECT_DOUBLE_EQ(h.unobserved_total, 4.0);
  ASSERT_EQ(h.unobserved_sampled, 2u);
  double unobserved_weight = 0;
  for (size_t i = h.known; i < h.keys.size(); ++i) {
    EXPECT_EQ(h.labels[i], 0.0);
    EXPECT_EQ(t.Find(h.keys[i]), nullptr) << "only unobserved cells are sampled";
    unobserved_weight += h.weights[i];
  }
  // Half the known cells withheld: five times the reference share.
  EXPECT_NEAR(unobserved_weight, kUnobservedWeight * (0.5 / kReferenceShare) * 4.0, 1e-12);
  EXPECT_DOUBLE_EQ(h.weights[1], 2.0) << "a known cell keeps its weight";
  // Asking for more than there are takes every one of them once.
  HeldOutCells all = SampleHeldOut(t, held, 100, 7);
  EXPECT_EQ(all.unobserved_sampled, 4u);
}

TEST(Calibration, TheBaseRateIsTheColumnsShareOfHoldingCells) {
  RelationTensor t = Small();
  auto rate = BaseRate(t);
  const CellKey cut{t.objects().Find("d"), t.actions().Find("cut"), t.roles().Find("null")};
  // cut/null: positive weight 2, known weight 4, one unobserved object (d).
  EXPECT_NEAR(rate(cut), (kReferenceShare * 2.0 + 1) / (kReferenceShare * 4.0 + kUnobservedWeight * 1 + 2),
              1e-12);
  const CellKey stir{t.objects().Find("d"), t.actions().Find("stir"), t.roles().Find("with")};
  EXPECT_NEAR(rate(stir),
              (kReferenceShare * 1.0 + 1) / (kReferenceShare * 1.0 + kUnobservedWeight * 3 + 2),
              1e-12);
}

// 20 positive-only rows in the shape of a kitchen: no learner may make an
// unseen cell nearly certain from so little.
RelationTensor TinyPositiveOnly() {
  RelationTensor t;
  const char* foods[] = {"cucumber", "carrot", "banana", "zucchini", "apple"};
  for (const char* f : foods) {
    EXPECT_TRUE(t.Add(f, "cut", "null").ok());
    EXPECT_TRUE(t.Add(f, "pick place", "null").ok());
  }
  for (const char* f : {"cucumber", "carrot", "banana", "zucchini"}) {
    EXPECT_TRUE(t.Add(f, "drop", "null").ok());
  }
  EXPECT_TRUE(t.Add("knife", "cut", "with").ok());
  EXPECT_TRUE(t.Add("cleaver", "cut", "with").ok());
  EXPECT_TRUE(t.Add("knife", "stir", "with").ok());
  EXPECT_TRUE(t.Add("spoon", "stir", "with").ok());
  EXPECT_TRUE(t.Add("board", "cut", "on").ok());
  EXPECT_TRUE(t.Add("table", "pick place", "from").ok());
  EXPECT_EQ(t.cells().size(), 20u);
  return t;
}

class TinyTable : public ::testing::TestWithParam<std::string> {};

TEST_P(TinyTable, GivesModestProbabilitiesToEveryUnseenCell) {
  auto learner = MakeLearner(GetParam());
  ASSERT_TRUE(learner.ok());
  RelationTensor t = TinyPositiveOnly();
  FitOptions options;
  auto model = (*learner)->Fit(t, options);
  ASSERT_TRUE(model.ok()) << model.status();
  double highest = 0;
  std::string where;
  for (int32_t o = 0; o < t.objects().size(); ++o) {
    for (int32_t a = 0; a < t.actions().size(); ++a) {
      for (int32_t r = 0; r < t.roles().size(); ++r) {
        CellKey k{o, a, r};
        if (t.Find(k) != nullptr) continue;
        Prediction p;
        (*model)->Predict(std::span<const CellKey>(&k, 1), std::span<Prediction>(&p, 1));
        EXPECT_GE(p.score, 0.0);
        EXPECT_LE(p.confidence, 1.0);
        if (p.score > highest) {
          highest = p.score;
          where = t.objects().Name(o) + " " + t.actions().Name(a) + " " + t.roles().Name(r);
        }
      }
    }
  }
  EXPECT_LT(highest, 0.9) << "highest probability of an unseen cell: " << where;
  // The table has one known cell: its confidence is bounded by that evidence.
  const CellKey table_cut{t.objects().Find("table"), t.actions().Find("cut"),
                          t.roles().Find("with")};
  EXPECT_LE((*model)->Predict("table", "cut", "with")->confidence, 0.5 + 1e-12);
  EXPECT_LE((*model)->EvidenceBound(table_cut), 0.5 + 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Learners, TinyTable, ::testing::Values("ha", "mmr"));

class PlantedCalibration : public ::testing::TestWithParam<std::string> {};

// On planted data whose withheld cells are known, the calibrated probability
// of an unseen cell is close to how often such cells hold.
TEST_P(PlantedCalibration, ProbabilitiesMatchHowOftenUnseenCellsHold) {
  auto learner = MakeLearner(GetParam());
  ASSERT_TRUE(learner.ok());
  testing::Planted planted = testing::MakePlanted(3, 40, 9, 0.15, 11);
  FitOptions options;
  auto model = (*learner)->Fit(planted.tensor, options);
  ASSERT_TRUE(model.ok()) << model.status();
  std::vector<CellKey> keys = planted.held_true;
  keys.insert(keys.end(), planted.held_false.begin(), planted.held_false.end());
  std::vector<double> labels(planted.held_true.size(), 1.0);
  labels.resize(keys.size(), 0.0);
  std::vector<Prediction> preds(keys.size());
  (*model)->Predict(keys, preds);
  std::vector<double> p(keys.size()), ones(keys.size(), 1.0);
  for (size_t i = 0; i < p.size(); ++i) p[i] = preds[i].score;
  CalibrationReport r = MeasureCalibration(p, labels, ones);
  EXPECT_LT(r.ece, 0.05) << "ECE on " << keys.size() << " unseen cells";
  const double rate = std::accumulate(labels.begin(), labels.end(), 0.0) / labels.size();
  const double mean = std::accumulate(p.begin(), p.end(), 0.0) / p.size();
  EXPECT_LT(std::abs(mean - rate), 0.05) << "mean probability " << mean << ", rate " << rate;
  // The served threshold admits mostly true cells.
  size_t admitted = 0, right = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    if (p[i] < 0.5) continue;
    ++admitted;
    right += labels[i] > 0.5;
  }
  EXPECT_GE(right * 10, admitted * 7) << right << " of " << admitted << " cells at >= 0.5 hold";
}

INSTANTIATE_TEST_SUITE_P(Learners, PlantedCalibration, ::testing::Values("ha", "mmr"));

}  // namespace
}  // namespace roar::learners
