// Tests of the evaluation metrics.
#include "roar/learners/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace roar::learners {
namespace {

TEST(Metrics, AucCountsTiesAsOneHalf) {
  const std::vector<double> labels = {1, 1, 0, 0};
  EXPECT_DOUBLE_EQ(RocAuc(labels, std::vector<double>{4, 3, 2, 1}), 1.0);
  EXPECT_DOUBLE_EQ(RocAuc(labels, std::vector<double>{1, 2, 3, 4}), 0.0);
  EXPECT_DOUBLE_EQ(RocAuc(labels, std::vector<double>{1, 1, 1, 1}), 0.5);
  // One positive above both negatives, one tied with a negative: (2 + 1.5) / 4.
  EXPECT_DOUBLE_EQ(RocAuc(labels, std::vector<double>{3, 2, 2, 1}), 0.875);
  EXPECT_TRUE(std::isnan(RocAuc(std::vector<double>{1, 1}, std::vector<double>{1, 2})));
}

TEST(Metrics, TiesTakeTheirMeanRank) {
  EXPECT_DOUBLE_EQ(MeanTieRank(5, std::vector<double>{1, 2, 3}), 1.0);
  EXPECT_DOUBLE_EQ(MeanTieRank(2, std::vector<double>{3, 2, 1}), 2.5);
  // All equal among 9 others: the mean of ranks 1..10.
  EXPECT_DOUBLE_EQ(MeanTieRank(0, std::vector<double>(9, 0.0)), 5.5);
}

TEST(Metrics, SummarizesRanks) {
  const std::vector<double> ranks = {1, 2, 4, 20};
  RankingSummary s = SummarizeRanks(ranks);
  EXPECT_DOUBLE_EQ(s.mrr, (1 + 0.5 + 0.25 + 0.05) / 4);
  EXPECT_DOUBLE_EQ(s.hits1, 0.25);
  EXPECT_DOUBLE_EQ(s.hits3, 0.5);
  EXPECT_DOUBLE_EQ(s.hits10, 0.75);
  EXPECT_DOUBLE_EQ(s.mean_rank, 6.75);
  EXPECT_EQ(s.count, 4u);
}

TEST(Metrics, AccuracyUsesTheThreshold) {
  EXPECT_DOUBLE_EQ(Accuracy(std::vector<double>{1, 0, 1}, std::vector<double>{0.9, 0.2, 0.4}),
                   2.0 / 3);
  EXPECT_DOUBLE_EQ(Accuracy(std::vector<double>{1, 0, 1}, std::vector<double>{0.9, 0.2, 0.4}, 0.3),
                   1.0);
}

TEST(Metrics, BootstrapIntervalBracketsTheEstimate) {
  std::vector<double> labels, scores;
  for (int i = 0; i < 200; ++i) {
    labels.push_back(i % 2);
    scores.push_back((i % 2) * 0.3 + (i % 7) * 0.1);
  }
  const Interval auc = BootstrapAuc(labels, scores, 300, 3);
  EXPECT_DOUBLE_EQ(auc.value, RocAuc(labels, scores));
  EXPECT_LE(auc.low, auc.value);
  EXPECT_GE(auc.high, auc.value);
  EXPECT_LT(auc.high - auc.low, 0.3);
  const Interval mrr = BootstrapMrr(std::vector<double>{1, 1, 2, 4}, 200, 5);
  EXPECT_DOUBLE_EQ(mrr.value, (1 + 1 + 0.5 + 0.25) / 4);
  EXPECT_GE(mrr.low, 0.25);
  EXPECT_LE(mrr.high, 1.0);
}

}  // namespace
}  // namespace roar::learners
