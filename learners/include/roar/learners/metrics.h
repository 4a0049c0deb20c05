// Evaluation metrics: accuracy, ROC AUC, filtered ranks with mean rank for
// ties, MRR / Hits@k, and bootstrap 95 % intervals.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace roar::learners {

// Fraction of labels (>= 0.5 is positive) whose score falls on the same side
// of `threshold`. NaN for no items.
double Accuracy(std::span<const double> labels, std::span<const double> scores,
                double threshold = 0.5);

// Area under the ROC curve (the probability that a positive outscores a
// negative, ties counting one half). NaN without both classes.
double RocAuc(std::span<const double> labels, std::span<const double> scores);

// The rank of `truth` among `candidates` (the true item excluded from them):
// 1 + #greater + #equal / 2, so that ties take their mean rank.
double MeanTieRank(double truth, std::span<const double> candidates);

// Ranking quality over a set of ranks.
struct RankingSummary {
  double mrr = 0.0;
  double hits1 = 0.0, hits3 = 0.0, hits10 = 0.0;
  double mean_rank = 0.0;
  size_t count = 0;
};
RankingSummary SummarizeRanks(std::span<const double> ranks);

// A point estimate with its bootstrap 95 % percentile interval.
struct Interval {
  double value = 0.0, low = 0.0, high = 0.0;
};

// Bootstraps `statistic` over `n` items: resamples indices with replacement
// `resamples` times and takes the 2.5 and 97.5 percentiles; `value` is the
// statistic on all items.
Interval Bootstrap(size_t n, const std::function<double(std::span<const size_t>)>& statistic,
                   int resamples = 1000, uint64_t seed = 7);

// Bootstrapped AUC and MRR shortcuts.
Interval BootstrapAuc(std::span<const double> labels, std::span<const double> scores,
                      int resamples = 1000, uint64_t seed = 7);
Interval BootstrapMrr(std::span<const double> ranks, int resamples = 1000, uint64_t seed = 7);
Interval BootstrapHits(std::span<const double> ranks, int k, int resamples = 1000,
                       uint64_t seed = 7);

}  // namespace roar::learners
