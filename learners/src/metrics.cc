// Evaluation metrics and bootstrap intervals.
#include "roar/learners/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

namespace roar::learners {

double Accuracy(std::span<const double> labels, std::span<const double> scores, double threshold) {
  if (labels.empty()) return std::numeric_limits<double>::quiet_NaN();
  size_t right = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    right += (labels[i] >= 0.5) == (scores[i] >= threshold);
  }
  return static_cast<double>(right) / static_cast<double>(labels.size());
}

double RocAuc(std::span<const double> labels, std::span<const double> scores) {
  std::vector<size_t> order(labels.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return scores[a] < scores[b]; });
  // Mann–Whitney U with mid-ranks for ties.
  double pos = 0, neg = 0, rank_sum = 0;
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j < order.size() && scores[order[j]] == scores[order[i]]) ++j;
    const double mid = 0.5 * static_cast<double>(i + 1 + j);
    for (size_t t = i; t < j; ++t) {
      if (labels[order[t]] >= 0.5) {
        rank_sum += mid;
        pos += 1;
      } else {
        neg += 1;
      }
    }
    i = j;
  }
  if (pos == 0 || neg == 0) return std::numeric_limits<double>::quiet_NaN();
  return (rank_sum - pos * (pos + 1) / 2) / (pos * neg);
}

double MeanTieRank(double truth, std::span<const double> candidates) {
  double greater = 0, equal = 0;
  for (double c : candidates) {
    greater += c > truth;
    equal += c == truth;
  }
  return 1.0 + greater + equal / 2.0;
}

RankingSummary SummarizeRanks(std::span<const double> ranks) {
  RankingSummary s;
  s.count = ranks.size();
  if (ranks.empty()) return s;
  for (double r : ranks) {
    s.mrr += 1.0 / r;
    s.hits1 += r <= 1.0;
    s.hits3 += r <= 3.0;
    s.hits10 += r <= 10.0;
    s.mean_rank += r;
  }
  const double n = static_cast<double>(ranks.size());
  s.mrr /= n;
  s.hits1 /= n;
  s.hits3 /= n;
  s.hits10 /= n;
  s.mean_rank /= n;
  return s;
}

Interval Bootstrap(size_t n, const std::function<double(std::span<const size_t>)>& statistic,
                   int resamples, uint64_t seed) {
  std::vector<size_t> all(n);
  std::iota(all.begin(), all.end(), 0);
  Interval out;
  out.value = statistic(all);
  if (n == 0 || resamples <= 0) {
    out.low = out.high = out.value;
    return out;
  }
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  std::vector<double> stats;
  std::vector<size_t> idx(n);
  for (int b = 0; b < resamples; ++b) {
    for (auto& i : idx) i = pick(rng);
    const double v = statistic(idx);
    if (std::isfinite(v)) stats.push_back(v);
  }
  if (stats.empty()) {
    out.low = out.high = out.value;
    return out;
  }
  std::sort(stats.begin(), stats.end());
  auto at = [&](double q) {
    const auto i = static_cast<size_t>(std::clamp(q * static_cast<double>(stats.size() - 1), 0.0,
                                                  static_cast<double>(stats.size() - 1)));
    return stats[i];
  };
  out.low = at(0.025);
  out.high = at(0.975);
  return out;
}

Interval BootstrapAuc(std::span<const double> labels, std::span<const double> scores, int resamples,
                      uint64_t seed) {
  return Bootstrap(
      labels.size(),
      [&](std::span<const size_t> idx) {
        std::vector<double> l, s;
        l.reserve(idx.size());
        s.reserve(idx.size());
        for (size_t i : idx) {
          l.push_back(labels[i]);
          s.push_back(scores[i]);
        }
        return RocAuc(l, s);
      },
      resamples, seed);
}

namespace {
Interval BootstrapMean(std::span<const double> values, int resamples, uint64_t seed) {
  return Bootstrap(
      values.size(),
      [&](std::span<const size_t> idx) {
        double sum = 0;
        for (size_t i : idx) sum += values[i];
        return idx.empty() ? 0.0 : sum / static_cast<double>(idx.size());
      },
      resamples, seed);
}
}  // namespace

Interval BootstrapMrr(std::span<const double> ranks, int resamples, uint64_t seed) {
  std::vector<double> rr;
  for (double r : ranks) rr.push_back(1.0 / r);
  return BootstrapMean(rr, resamples, seed);
}

Interval BootstrapHits(std::span<const double> ranks, int k, int resamples, uint64_t seed) {
  std::vector<double> hit;
  for (double r : ranks) hit.push_back(r <= k ? 1.0 : 0.0);
  return BootstrapMean(hit, resamples, seed);
}

}  // namespace roar::learners
