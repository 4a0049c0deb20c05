// Private helpers shared by the learners.
#include "fit_support.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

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
  double a = 1.0, b = 0.0;  // on the standardised decision
  for (int iter = 0; iter < 50; ++iter) {
    double ga = 0, gb = 0, haa = 1e-6, hab = 0, hbb = 1e-6;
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
    // A small ridge on the slope keeps separable data finite.
    ga += 1e-3 * a;
    haa += 1e-3;
    const double det = haa * hbb - hab * hab;
    if (det <= 0) break;
    const double da = (hbb * ga - hab * gb) / det;
    const double db = (haa * gb - hab * ga) / det;
    a -= da;
    b -= db;
    if (std::abs(da) + std::abs(db) < 1e-9) break;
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
  for (const Cell& cell : tensor.cells()) c.known.push_back(PackKey(cell.key));
  std::sort(c.known.begin(), c.known.end());
  return c;
}

namespace {

// Fits the score mapping of `model` on the decisions of `scorer` for the
// cells of `positives` against as many unobserved cells of `tensor` (half of
// them those cells with the role or the object replaced); both classes weigh
// the same, so that 0.5 separates cells like the positives from unobserved ones.
void FitMapping(const RelationTensor& tensor, const std::vector<Cell>& positives,
                const Model& scorer, uint64_t seed, Model& model) {
  std::mt19937_64 rng(seed ^ 0x5eedULL);
  std::vector<CellKey> keys;
  std::vector<double> labels, weights;
  double positive_weight = 0;
  for (const Cell& c : positives) {
    keys.push_back(c.key);
    labels.push_back(c.score);
    weights.push_back(c.weight);
    positive_weight += c.weight;
  }
  std::uniform_int_distribution<int32_t> po(0, tensor.objects().size() - 1),
      pa(0, tensor.actions().size() - 1), pr(0, tensor.roles().size() - 1);
  std::uniform_int_distribution<size_t> pick(0, positives.size() - 1);
  const size_t want = positives.size();
  size_t negatives = 0;
  for (size_t tries = 0; negatives < want && tries < 20 * want; ++tries) {
    CellKey k = positives[pick(rng)].key;
    switch (tries % 4) {
      case 0:
        k.role = pr(rng);
        break;
      case 1:
        k.object = po(rng);
        break;
      default:
        k = CellKey{po(rng), pa(rng), pr(rng)};
    }
    if (tensor.Find(k)) continue;
    keys.push_back(k);
    labels.push_back(0.0);
    ++negatives;
  }
  weights.resize(keys.size(),
                 negatives > 0 ? positive_weight / static_cast<double>(negatives) : 1.0);
  std::vector<double> d(keys.size());
  scorer.Decide(keys, d);
  auto [scale, offset] = FitCalibration(d, labels, weights);
  model.common().calib_scale = scale;
  model.common().calib_offset = offset;
}

}  // namespace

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

absl::Status Calibrate(const Learner& learner, const RelationTensor& tensor,
                       const FitOptions& options, const std::string& how, Model& model) {
  const auto& cells = tensor.cells();
  if (how == "holdout" && cells.size() >= 20) {
    // Withhold a tenth of the cells (at most 5000), fit the same learner on
    // the rest and map its decisions on what it did not see.
    std::mt19937_64 rng(options.seed ^ 0xca11ULL);
    std::vector<size_t> order(cells.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    order.resize(std::min<size_t>(5000, std::max<size_t>(2, cells.size() / 10)));
    std::vector<char> held(cells.size(), 0);
    std::vector<Cell> positives;
    for (size_t i : order) {
      held[i] = 1;
      positives.push_back(cells[i]);
    }
    RelationTensor rest = Subset(tensor, [&](size_t i) { return !held[i]; });
    if (CheckTrainable(rest).ok()) {
      FitOptions aux;
      aux.stop = options.stop;
      aux.threads = options.threads;
      aux.seed = options.seed;
      aux.params = options.params;
      aux.params["calibration"] = "train";
      auto scorer = learner.Fit(rest, aux);
      if (!scorer.ok()) return scorer.status();
      FitMapping(tensor, positives, **scorer, options.seed, model);
      return absl::OkStatus();
    }
  }
  std::vector<Cell> sample = cells;
  std::mt19937_64 rng(options.seed ^ 0x5a3bULL);
  std::shuffle(sample.begin(), sample.end(), rng);
  sample.resize(std::min<size_t>(sample.size(), 20000));
  FitMapping(tensor, sample, model, options.seed, model);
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

}  // namespace roar::learners::internal
