// Calibration figures, held-out cells and the per-column base rate.
#include "roar/learners/calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <utility>

namespace roar::learners {
namespace {

using Column = std::pair<int32_t, int32_t>;

std::vector<Column> ColumnsOf(const RelationTensor& t) {
  std::set<Column> s;
  for (const Cell& c : t.cells()) s.emplace(c.key.action, c.key.role);
  return {s.begin(), s.end()};
}

}  // namespace

CalibrationReport MeasureCalibration(std::span<const double> probabilities,
                                     std::span<const double> labels,
                                     std::span<const double> weights, int bins) {
  CalibrationReport r;
  r.cells = probabilities.size();
  const int n_bins = std::max(1, bins);
  r.bins.resize(static_cast<size_t>(n_bins));
  for (int b = 0; b < n_bins; ++b) {
    r.bins[static_cast<size_t>(b)].lower = static_cast<double>(b) / n_bins;
    r.bins[static_cast<size_t>(b)].upper = static_cast<double>(b + 1) / n_bins;
  }
  double w_sum = 0, ll = 0, brier = 0;
  std::vector<double> p_sum(static_cast<size_t>(n_bins), 0), y_sum(static_cast<size_t>(n_bins), 0);
  for (size_t i = 0; i < probabilities.size(); ++i) {
    const double p = std::isfinite(probabilities[i]) ? std::clamp(probabilities[i], 0.0, 1.0) : 0.0;
    const double y = std::clamp(labels[i], 0.0, 1.0);
    const double w = weights[i];
    const double pc = std::clamp(p, 1e-6, 1 - 1e-6);
    ll -= w * (y * std::log(pc) + (1 - y) * std::log(1 - pc));
    brier += w * (p - y) * (p - y);
    w_sum += w;
    (y >= 0.5 ? r.positive_weight : r.negative_weight) += w;
    const auto b = static_cast<size_t>(std::min(n_bins - 1, static_cast<int>(p * n_bins)));
    r.bins[b].weight += w;
    r.bins[b].count += 1;
    p_sum[b] += w * p;
    y_sum[b] += w * y;
  }
  if (w_sum <= 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    r.log_loss = r.brier = r.ece = nan;
    return r;
  }
  r.log_loss = ll / w_sum;
  r.brier = brier / w_sum;
  for (size_t b = 0; b < r.bins.size(); ++b) {
    CalibrationBin& bin = r.bins[b];
    if (bin.weight <= 0) continue;
    bin.mean_predicted = p_sum[b] / bin.weight;
    bin.observed_rate = y_sum[b] / bin.weight;
    r.ece += bin.weight / w_sum * std::abs(bin.mean_predicted - bin.observed_rate);
  }
  return r;
}

HeldOutCells SampleHeldOut(const RelationTensor& full, std::span<const char> held,
                           size_t max_unobserved, uint64_t seed) {
  HeldOutCells out;
  for (size_t i = 0; i < held.size() && i < full.cells().size(); ++i) {
    if (!held[i]) continue;
    const Cell& c = full.cells()[i];
    out.keys.push_back(c.key);
    out.labels.push_back(c.score);
    out.weights.push_back(c.weight);
    ++out.known;
    ++(c.score >= 0.5 ? out.known_positive : out.known_negative);
  }
  const std::vector<Column> columns = ColumnsOf(full);
  const double grid = static_cast<double>(full.objects().size()) * static_cast<double>(columns.size());
  const double unobserved = grid - static_cast<double>(full.cells().size());
  if (unobserved < 1 || columns.empty()) return out;
  out.unobserved_total = unobserved;
  const size_t want = std::min(static_cast<size_t>(unobserved), std::max<size_t>(max_unobserved, 1));
  std::vector<CellKey> sample;
  if (static_cast<double>(want) >= unobserved) {
    for (int32_t o = 0; o < full.objects().size(); ++o) {
      for (const auto& [a, r] : columns) {
        CellKey k{o, a, r};
        if (full.Find(k) == nullptr) sample.push_back(k);
      }
    }
  } else {
    std::mt19937_64 rng(seed ^ 0x0b5e7ULL);
    std::uniform_int_distribution<int32_t> po(0, full.objects().size() - 1);
    std::uniform_int_distribution<size_t> pc(0, columns.size() - 1);
    std::set<uint64_t> taken;
    for (size_t tries = 0; sample.size() < want && tries < 50 * want; ++tries) {
      const Column& col = columns[pc(rng)];
      CellKey k{po(rng), col.first, col.second};
      if (full.Find(k) != nullptr || !taken.insert(PackKey(k)).second) continue;
      sample.push_back(k);
    }
  }
  if (sample.empty()) return out;
  const double share =
      static_cast<double>(out.known) / static_cast<double>(std::max<size_t>(1, full.cells().size()));
  const double w = kUnobservedWeight * (share / kReferenceShare) * unobserved /
                   static_cast<double>(sample.size());
  for (const CellKey& k : sample) {
    out.keys.push_back(k);
    out.labels.push_back(0.0);
    out.weights.push_back(w);
  }
  out.unobserved_sampled = sample.size();
  return out;
}

std::function<double(const CellKey&)> BaseRate(const RelationTensor& train) {
  // Per column: positive weight and known weight, and how many objects hold a cell of it.
  std::map<Column, std::pair<double, double>> weight;
  std::map<Column, size_t> known;
  for (const Cell& c : train.cells()) {
    auto& [pos, all] = weight[{c.key.action, c.key.role}];
    pos += c.weight * c.score;
    all += c.weight;
    ++known[{c.key.action, c.key.role}];
  }
  const double objects = train.objects().size();
  std::map<Column, double> rate;
  for (const auto& [col, w] : weight) {
    const double unobserved = std::max(0.0, objects - static_cast<double>(known[col]));
    rate[col] = (kReferenceShare * w.first + 1) /
                (kReferenceShare * w.second + kUnobservedWeight * unobserved + 2);
  }
  // A column without any known cell: one pseudo-cell of each label over all objects.
  const double empty = 1.0 / (kUnobservedWeight * objects + 2);
  return [rate = std::move(rate), empty](const CellKey& k) {
    auto it = rate.find({k.action, k.role});
    return it == rate.end() ? empty : it->second;
  };
}

}  // namespace roar::learners
