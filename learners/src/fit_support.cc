// Private helpers shared by the learners.
#include "fit_support.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "roar/learners/calibration.h"
#include "roar/learners/lexicon.h"

namespace roar::learners::internal {

absl::Status CheckTrainable(const RelationTensor& tensor) {
  if (tensor.cells().empty()) {
    return absl::InvalidArgumentError("the tensor is empty: no known cell to learn from");
  }
  std::vector<char> row(static_cast<size_t>(tensor.objects().size()), 0);
  double low = 1.0, high = 0.0;
  for (const Cell& c : tensor.cells()) {
    row[static_cast<size_t>(c.key.object)] = 1;
    low = std::min(low, c.score);
    high = std::max(high, c.score);
  }
  if (tensor.objects().size() < 2) {
    return absl::InvalidArgumentError(absl::StrCat("the tensor has a single object (",
                                                   tensor.objects().Name(0),
                                                   "): nothing to compare it with"));
  }
  if (high < 0.5) {
    return absl::InvalidArgumentError("no known cell holds (every score is below 0.5)");
  }
  const double rows = static_cast<double>(std::count(row.begin(), row.end(), 1));
  const double grid = rows * tensor.actions().size() * tensor.roles().size();
  if (low == high && static_cast<double>(tensor.cells().size()) >= grid) {
    return absl::InvalidArgumentError(
        "every score is equal and no cell is unobserved: there is nothing to rank");
  }
  return absl::OkStatus();
}

double ParamReader::Double(const std::string& name, double fallback, double low, double high) {
  double v = fallback;
  auto it = params_.find(name);
  if (it != params_.end()) {
    const std::string& text = it->second;
    char* end = nullptr;
    v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < low ||
        v > high) {
      if (error_.ok()) {
        error_ = absl::InvalidArgumentError(absl::StrCat(
            "parameter ", name, "=", text, ": expected a number in [", low, ", ", high, "]"));
      }
      v = fallback;
    }
  }
  std::string shown = absl::StrCat(v);
  used_[name] = shown;
  return v;
}

int ParamReader::Int(const std::string& name, int fallback, int low, int high) {
  int v = fallback;
  auto it = params_.find(name);
  if (it != params_.end()) {
    const std::string& text = it->second;
    auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || v < low ||
        v > high) {
      if (error_.ok()) {
        error_ = absl::InvalidArgumentError(absl::StrCat(
            "parameter ", name, "=", text, ": expected an integer in [", low, ", ", high, "]"));
      }
      v = fallback;
    }
  }
  used_[name] = std::to_string(v);
  return v;
}

std::string ParamReader::Choice(const std::string& name, const std::string& fallback,
                                const std::vector<std::string>& choices) {
  std::string v = fallback;
  auto it = params_.find(name);
  if (it != params_.end()) {
    if (std::find(choices.begin(), choices.end(), it->second) == choices.end()) {
      if (error_.ok()) {
        error_ = absl::InvalidArgumentError(absl::StrCat("parameter ", name, "=", it->second,
                                                         ": expected one of ",
                                                         absl::StrJoin(choices, ", ")));
      }
    } else {
      v = it->second;
    }
  }
  used_[name] = v;
  return v;
}

absl::Status ParamReader::Finish() const {
  if (!error_.ok()) return error_;
  for (const auto& [name, value] : params_) {
    if (!used_.contains(name)) {
      std::vector<std::string> known;
      for (const auto& [k, v] : used_) known.push_back(k);
      return absl::InvalidArgumentError(
          absl::StrCat("unknown parameter '", name, "'; known: ", absl::StrJoin(known, ", ")));
    }
  }
  return absl::OkStatus();
}

std::pair<double, double> FitCalibration(std::span<const double> decisions,
                                         std::span<const double> labels,
                                         std::span<const double> weights) {
  // Standardise first so that Newton's method starts well conditioned.
  double sw = 0, mean = 0, var = 0;
  for (size_t i = 0; i < decisions.size(); ++i) {
    sw += weights[i];
    mean += weights[i] * decisions[i];
  }
  if (sw <= 0) return {1.0, 0.0};
  mean /= sw;
  for (size_t i = 0; i < decisions.size(); ++i) {
    var += weights[i] * (decisions[i] - mean) * (decisions[i] - mean);
  }
  const double sd = std::sqrt(var / sw) > 1e-12 ? std::sqrt(var / sw) : 1.0;
  // Weighted cross-entropy against the labels (soft targets allowed) with a
  // small ridge on the slope, on the standardised decision; Newton's method
  // with a backtracking line search, so that it never diverges.
  const double ridge = 1e-3 * sw;
  auto objective = [&](double a, double b) {
    double f = 0.5 * ridge * a * a;
    for (size_t i = 0; i < decisions.size(); ++i) {
      const double t = a * (decisions[i] - mean) / sd + b;
      // log(1 + e^t) − y t, computed stably.
      const double softplus = t > 0 ? t + std::log1p(std::exp(-t)) : std::log1p(std::exp(t));
      f += weights[i] * (softplus - labels[i] * t);
    }
    return f;
  };
  double a = 1.0, b = 0.0;
  double f = objective(a, b);
  for (int iter = 0; iter < 100; ++iter) {
    double ga = ridge * a, gb = 0, haa = ridge + 1e-9 * sw, hab = 0, hbb = 1e-9 * sw;
    for (size_t i = 0; i < decisions.size(); ++i) {
      const double z = (decisions[i] - mean) / sd;
      const double p = 1.0 / (1.0 + std::exp(-(a * z + b)));
      const double g = weights[i] * (p - labels[i]);
      const double h = weights[i] * std::max(p * (1 - p), 1e-12);
      ga += g * z;
      gb += g;
      haa += h * z * z;
      hab += h * z;
      hbb += h;
    }
    const double det = haa * hbb - hab * hab;
    if (!(det > 0)) break;
    const double da = (hbb * ga - hab * gb) / det;
    const double db = (haa * gb - hab * ga) / det;
    double step = 1.0, next = f;
    for (int k = 0; k < 30; ++k, step *= 0.5) {
      next = objective(a - step * da, b - step * db);
      if (next <= f) break;
    }
    if (!(next <= f)) break;
    a -= step * da;
    b -= step * db;
    const bool done = std::abs(step * da) + std::abs(step * db) < 1e-10 || f - next < 1e-12 * sw;
    f = next;
    if (done) break;
  }
  if (!std::isfinite(a) || !std::isfinite(b)) return {1.0 / sd, -mean / sd};
  return {a / sd, b - a * mean / sd};
}

Model::Common MakeCommon(const RelationTensor& tensor) {
  Model::Common c;
  c.vocabulary.kind = tensor.kind();
  c.vocabulary.objects = tensor.objects().names();
  c.vocabulary.actions = tensor.actions().names();
  c.vocabulary.roles = tensor.roles().names();
  c.known.reserve(tensor.cells().size());
  const size_t roles = c.vocabulary.roles.size();
  c.object_evidence.assign(c.vocabulary.objects.size(), 0.0);
  c.column_evidence.assign(c.vocabulary.actions.size() * roles, 0.0);
  for (const Cell& cell : tensor.cells()) {
    c.known.push_back(PackKey(cell.key));
    c.object_evidence[static_cast<size_t>(cell.key.object)] += cell.weight;
    c.column_evidence[static_cast<size_t>(cell.key.action) * roles +
                      static_cast<size_t>(cell.key.role)] += cell.weight;
  }
  std::sort(c.known.begin(), c.known.end());
  return c;
}

double KnotLogit(const Model::Common& c, double d) {
  const auto& x = c.knot_decisions;
  const auto& y = c.knot_logits;
  if (x.empty()) return d;
  if (!std::isfinite(d)) return std::isnan(d) || d < 0 ? y.front() : y.back();
  if (d <= x.front()) return y.front();
  if (d >= x.back()) return y.back();
  const size_t k = static_cast<size_t>(std::upper_bound(x.begin(), x.end(), d) - x.begin());
  const double t = (d - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + t * (y[k] - y[k - 1]);
}

RelationTensor Subset(const RelationTensor& tensor, const std::function<bool(size_t)>& keep) {
  RelationTensor out(tensor.kind());
  for (const auto& n : tensor.objects().names()) out.AddObject(n);
  for (const auto& n : tensor.actions().names()) out.AddAction(n);
  for (const auto& n : tensor.roles().names()) out.AddRole(n);
  for (int32_t o = 0; o < tensor.objects().size(); ++o) {
    for (auto [f, v] : tensor.FeaturesOf(o)) {
      out.SetFeature(tensor.objects().Name(o), tensor.features().Name(f), v).IgnoreError();
    }
  }
  for (size_t i = 0; i < tensor.cells().size(); ++i) {
    if (!keep(i)) continue;
    const Cell& c = tensor.cells()[i];
    out.AddIds(c.key, c.score, c.weight).IgnoreError();
  }
  return out;
}

namespace {

// Knots of the decision -> logit(weighted share of cells at or below it)
// map: on a logistic scale of the share, so that the few cells at the top,
// where holding cells are, get as many knots as the many below.
void FitKnots(std::span<const double> decisions, std::span<const double> weights,
              Model::Common& c) {
  std::vector<size_t> order(decisions.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return decisions[a] < decisions[b]; });
  double total = 0;
  for (double w : weights) total += w;
  c.knot_decisions.clear();
  c.knot_logits.clear();
  if (order.empty() || total <= 0) return;
  // Distinct decisions with the share at their middle (ties share a place).
  std::vector<std::pair<double, double>> points;
  double below = 0;
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    double w = 0;
    while (j < order.size() && decisions[order[j]] == decisions[order[i]]) w += weights[order[j++]];
    const double share = (below + 0.5 * w) / total;
    points.emplace_back(decisions[order[i]], share);
    below += w;
    i = j;
  }
  const double eps = 0.5 / std::max(total, 1.0);
  auto logit = [&](double q) {
    q = std::clamp(q, eps, 1 - eps);
    return std::log(q / (1 - q));
  };
  // At most ~200 knots, evenly spaced in logit(share).
  const double z0 = logit(points.front().second), z1 = logit(points.back().second);
  const double step = std::max((z1 - z0) / 200.0, 1e-9);
  double next = z0;
  for (size_t k = 0; k < points.size(); ++k) {
    const double z = logit(points[k].second);
    if (z + 1e-12 < next && k + 1 != points.size()) continue;
    if (!c.knot_decisions.empty() && points[k].first <= c.knot_decisions.back()) continue;
    c.knot_decisions.push_back(points[k].first);
    c.knot_logits.push_back(z);
    next = z + step;
  }
}

// Fits the model's score mapping to out-of-sample decisions and their labels.
void FitMapping(std::span<const double> decisions, std::span<const double> labels,
                std::span<const double> weights, Model& model) {
  Model::Common& c = model.common();
  // A decision that is not a number (a degenerate fit) counts as the lowest.
  double lowest = std::numeric_limits<double>::infinity();
  for (double d : decisions) {
    if (std::isfinite(d)) lowest = std::min(lowest, d);
  }
  std::vector<double> finite(decisions.begin(), decisions.end());
  for (double& d : finite) {
    if (!std::isfinite(d)) d = std::isfinite(lowest) ? lowest : 0.0;
  }
  decisions = finite;
  FitKnots(decisions, weights, c);
  std::vector<double> z(decisions.size());
  for (size_t i = 0; i < z.size(); ++i) z[i] = KnotLogit(c, decisions[i]);
  // Platt's targets: a label y becomes y (N+ + 1) / (N+ + 2) + (1 − y) / (N− + 2),
  // N± the weight of each class, so that a few held-out cells give modest
  // probabilities and separable ones no infinite slope (Platt, 1999).
  double pos = 0, neg = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    pos += weights[i] * labels[i];
    neg += weights[i] * (1 - labels[i]);
  }
  const double hi = (pos + 1) / (pos + 2), lo = 1 / (neg + 2);
  std::vector<double> targets(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) targets[i] = labels[i] * hi + (1 - labels[i]) * lo;
  auto [scale, offset] = FitCalibration(z, targets, weights);
  c.calib_scale = scale;
  c.calib_offset = offset;
  if (!decisions.empty()) {
    auto [mn, mx] = std::minmax_element(decisions.begin(), decisions.end());
    c.calib_low = *mn;
    c.calib_high = *mx;
  }
}

}  // namespace

absl::Status Calibrate(const Learner& learner, const RelationTensor& tensor,
                       const FitOptions& options, const std::string& how, Model& model) {
  const auto& cells = tensor.cells();
  std::vector<double> decisions, labels, weights;
  if (how == "holdout" && cells.size() >= 5) {
    // Out-of-fold decisions: one withheld tenth (at most 5000 cells) for
    // large tensors; five folds covering every cell for small ones, where a
    // tenth would be a handful of cells.
    std::mt19937_64 rng(options.seed ^ 0xca11ULL);
    const int folds = cells.size() >= 200 ? 1 : 5;
    std::vector<int> fold(cells.size());
    for (size_t i = 0; i < fold.size(); ++i) fold[i] = static_cast<int>(i % 5);
    std::shuffle(fold.begin(), fold.end(), rng);
    if (folds == 1) {
      const size_t held = std::min<size_t>(5000, std::max<size_t>(2, cells.size() / 10));
      std::vector<size_t> order(cells.size());
      std::iota(order.begin(), order.end(), 0);
      std::shuffle(order.begin(), order.end(), rng);
      std::fill(fold.begin(), fold.end(), 1);
      for (size_t i = 0; i < held; ++i) fold[order[i]] = 0;
    }
    for (int f = 0; f < folds; ++f) {
      std::vector<char> held(cells.size());
      for (size_t i = 0; i < cells.size(); ++i) held[i] = fold[i] == f;
      RelationTensor rest = Subset(tensor, [&](size_t i) { return !held[i]; });
      if (!CheckTrainable(rest).ok()) continue;
      FitOptions aux;
      aux.stop = options.stop;
      aux.threads = options.threads;
      aux.seed = options.seed + static_cast<uint64_t>(f);
      aux.params = options.params;
      aux.params["calibration"] = "train";
      auto scorer = learner.Fit(rest, aux);
      if (!scorer.ok()) return scorer.status();
      HeldOutCells h = SampleHeldOut(tensor, held, 20000 / static_cast<size_t>(folds),
                                     options.seed + static_cast<uint64_t>(f));
      std::vector<double> d(h.keys.size());
      (*scorer)->Decide(h.keys, d);
      decisions.insert(decisions.end(), d.begin(), d.end());
      labels.insert(labels.end(), h.labels.begin(), h.labels.end());
      weights.insert(weights.end(), h.weights.begin(), h.weights.end());
    }
  }
  if (decisions.empty()) {
    // The training cells themselves (in-sample decisions, so higher than
    // unseen cells would get; at most 20,000 of them) against the unobserved ones.
    std::vector<char> some(cells.size(), 1);
    if (cells.size() > 20000) {
      std::mt19937_64 rng(options.seed ^ 0x5a3bULL);
      std::bernoulli_distribution keep(20000.0 / static_cast<double>(cells.size()));
      for (auto& k : some) k = keep(rng);
    }
    HeldOutCells h = SampleHeldOut(tensor, some, 20000, options.seed);
    decisions.resize(h.keys.size());
    model.Decide(h.keys, decisions);
    labels = std::move(h.labels);
    weights = std::move(h.weights);
  }
  FitMapping(decisions, labels, weights, model);
  return absl::OkStatus();
}

void ParallelFor(int threads, size_t n, const std::function<void(size_t, size_t, int)>& fn) {
  const size_t t = std::max<size_t>(1, std::min<size_t>(static_cast<size_t>(threads), n));
  if (t <= 1) {
    fn(0, n, 0);
    return;
  }
  std::vector<std::jthread> pool;
  for (size_t i = 0; i < t; ++i) {
    pool.emplace_back([&, i] { fn(n * i / t, n * (i + 1) / t, static_cast<int>(i)); });
  }
}

bool HasLexicalFeatures(const RelationTensor& tensor) {
  const auto& names = tensor.features().names();
  return std::any_of(names.begin(), names.end(),
                     [](const std::string& n) { return IsLexicalFeature(n); });
}

bool HasOtherFeatures(const RelationTensor& tensor) {
  const auto& names = tensor.features().names();
  return std::any_of(names.begin(), names.end(),
                     [](const std::string& n) { return !IsLexicalFeature(n); });
}

std::vector<Params> CrossWith(const std::vector<Params>& grid, const std::string& name,
                              std::initializer_list<const char*> values) {
  std::vector<Params> out;
  out.reserve(grid.size() * values.size());
  for (const Params& p : grid) {
    for (const char* v : values) {
      Params q = p;
      q[name] = v;
      out.push_back(std::move(q));
    }
  }
  return out;
}

}  // namespace roar::learners::internal
