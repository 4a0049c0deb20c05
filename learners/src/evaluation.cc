// Relation CSVs, baselines, link-prediction and classification evaluation,
// parameter selection and withhold-and-refit validation.
#include "roar/learners/evaluation.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "csv.h"
#include "fit_support.h"
#include "roar/common/status.h"

namespace roar::learners {
namespace {

absl::StatusOr<double> ParseNumber(const std::string& text, const std::string& where) {
  char* end = nullptr;
  const std::string t(absl::StripAsciiWhitespace(text));
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || end != t.c_str() + t.size()) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": expected a number, got '", text, "'"));
  }
  if (!std::isfinite(v)) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": '", text, "' is not finite"));
  }
  return v;
}

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::NotFoundError(absl::StrCat("cannot read ", path));
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::unordered_set<uint64_t> KeysOf(const RelationTensor& tensor) {
  std::unordered_set<uint64_t> keys;
  for (const Cell& c : tensor.cells()) keys.insert(PackKey(c.key));
  return keys;
}

}  // namespace

absl::StatusOr<CellTable> ParseCellsCsv(std::string_view text, const std::string& name) {
  ROAR_ASSIGN_OR_RETURN(auto rows, internal::ParseCsv(text, name));
  if (rows.empty())
    return absl::InvalidArgumentError(absl::StrCat(name, ": empty file, expected a header"));
  const auto& header = rows[0].fields;
  auto col = [&](std::initializer_list<const char*> names) -> int {
    for (size_t i = 0; i < header.size(); ++i) {
      const std::string h = absl::AsciiStrToLower(absl::StripAsciiWhitespace(header[i]));
      for (const char* n : names) {
        if (h == n) return static_cast<int>(i);
      }
    }
    return -1;
  };
  CellTable table;
  int co = col({"head"}), ca = col({"relation"}), cr = col({"tail"});
  if (co >= 0 && ca >= 0 && cr >= 0) {
    table.kind = TensorKind::kGraph;
  } else {
    co = col({"object"});
    ca = col({"action"});
    cr = col({"preposition", "role"});
    if (co < 0 || ca < 0 || cr < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(name,
                       ":1:1: expected a header 'head,relation,tail' or "
                       "'object,action,preposition[,score][,weight]'"));
    }
  }
  const int cs = col({"score"}), cw = col({"weight"});
  for (size_t i = 1; i < rows.size(); ++i) {
    const auto& f = rows[i].fields;
    const std::string where = absl::StrCat(name, ":", rows[i].line);
    if (f.size() != header.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ":1: expected ", header.size(), " fields, got ", f.size()));
    }
    NamedCell c;
    c.object = std::string(absl::StripAsciiWhitespace(f[static_cast<size_t>(co)]));
    c.action = std::string(absl::StripAsciiWhitespace(f[static_cast<size_t>(ca)]));
    c.role = std::string(absl::StripAsciiWhitespace(f[static_cast<size_t>(cr)]));
    if (c.object.empty() || c.action.empty() || c.role.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": empty entity name"));
    }
    if (cs >= 0) {
      ROAR_ASSIGN_OR_RETURN(c.score, ParseNumber(f[static_cast<size_t>(cs)],
                                                 absl::StrCat(where, ":", cs + 1, ": score")));
      if (c.score < 0 || c.score > 1) {
        return absl::InvalidArgumentError(
            absl::StrCat(where, ":", cs + 1, ": score ", c.score, " is not in [0, 1]"));
      }
    }
    if (cw >= 0) {
      ROAR_ASSIGN_OR_RETURN(c.weight, ParseNumber(f[static_cast<size_t>(cw)],
                                                  absl::StrCat(where, ":", cw + 1, ": weight")));
      if (c.weight <= 0) {
        return absl::InvalidArgumentError(
            absl::StrCat(where, ":", cw + 1, ": weight must be positive"));
      }
    }
    table.cells.push_back(std::move(c));
  }
  return table;
}

absl::StatusOr<CellTable> ReadCellsCsv(const std::string& path) {
  ROAR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseCellsCsv(text, path);
}

absl::StatusOr<std::vector<NamedFeature>> ReadFeaturesCsv(const std::string& path) {
  ROAR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  ROAR_ASSIGN_OR_RETURN(auto rows, internal::ParseCsv(text, path));
  std::vector<NamedFeature> out;
  for (size_t i = 1; i < rows.size(); ++i) {
    const auto& f = rows[i].fields;
    const std::string where = absl::StrCat(path, ":", rows[i].line);
    if (f.size() != 3) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ":1: expected 3 fields object,feature,value, got ", f.size()));
    }
    NamedFeature nf{std::string(absl::StripAsciiWhitespace(f[0])),
                    std::string(absl::StripAsciiWhitespace(f[1])), 0.0};
    ROAR_ASSIGN_OR_RETURN(nf.value, ParseNumber(f[2], absl::StrCat(where, ":3: value")));
    out.push_back(std::move(nf));
  }
  return out;
}

absl::StatusOr<RelationTensor> BuildTensor(TensorKind kind, std::span<const NamedCell> cells,
                                           std::span<const NamedFeature> features,
                                           std::span<const NamedCell> extra) {
  RelationTensor t(kind);
  for (const NamedCell& c : cells) {
    ROAR_RETURN_IF_ERROR(t.Add(c.object, c.action, c.role, c.score, c.weight));
  }
  for (const NamedCell& c : extra) {
    t.AddObject(c.object);
    t.AddAction(c.action);
    t.AddRole(c.role);
  }
  for (const NamedFeature& f : features) {
    ROAR_RETURN_IF_ERROR(t.SetFeature(f.object, f.feature, f.value));
  }
  return t;
}

namespace {
std::unordered_map<std::string, int32_t> IndexOf(const std::vector<std::string>& names) {
  std::unordered_map<std::string, int32_t> m;
  m.reserve(names.size());
  for (size_t i = 0; i < names.size(); ++i) m.emplace(names[i], static_cast<int32_t>(i));
  return m;
}
}  // namespace

VocabularyIndex::VocabularyIndex(const Vocabulary& vocabulary)
    : objects_(IndexOf(vocabulary.objects)),
      actions_(IndexOf(vocabulary.actions)),
      roles_(IndexOf(vocabulary.roles)) {}

absl::StatusOr<CellKey> VocabularyIndex::Find(const NamedCell& c) const {
  auto o = objects_.find(c.object);
  if (o == objects_.end())
    return absl::NotFoundError(absl::StrCat("unknown object '", c.object, "'"));
  auto a = actions_.find(c.action);
  if (a == actions_.end())
    return absl::NotFoundError(absl::StrCat("unknown action '", c.action, "'"));
  auto r = roles_.find(c.role);
  if (r == roles_.end()) return absl::NotFoundError(absl::StrCat("unknown role '", c.role, "'"));
  return CellKey{o->second, a->second, r->second};
}

absl::StatusOr<std::vector<CellKey>> ToKeys(const Vocabulary& vocabulary,
                                            std::span<const NamedCell> cells) {
  const VocabularyIndex index(vocabulary);
  std::vector<CellKey> keys;
  keys.reserve(cells.size());
  for (const NamedCell& c : cells) {
    ROAR_ASSIGN_OR_RETURN(CellKey key, index.Find(c));
    keys.push_back(key);
  }
  return keys;
}

Scorer ScorerOf(const Model& model) {
  return
      [&model](std::span<const CellKey> cells, std::span<double> out) { model.Decide(cells, out); };
}

LinkReport EvaluateLinks(const Scorer& scorer, const Vocabulary& vocabulary,
                         std::span<const CellKey> test,
                         const std::unordered_set<uint64_t>& filter) {
  LinkReport report;
  const auto no = static_cast<int32_t>(vocabulary.objects.size());
  const auto nr = static_cast<int32_t>(vocabulary.roles.size());
  std::vector<CellKey> cand;
  std::vector<double> scores, others;
  auto rank = [&](const CellKey& truth, bool tail) {
    cand.clear();
    const int32_t n = tail ? nr : no;
    for (int32_t i = 0; i < n; ++i) {
      CellKey k = truth;
      (tail ? k.role : k.object) = i;
      cand.push_back(k);
    }
    scores.assign(cand.size(), 0.0);
    scorer(cand, scores);
    const int32_t self = tail ? truth.role : truth.object;
    others.clear();
    for (int32_t i = 0; i < n; ++i) {
      if (i == self || filter.contains(PackKey(cand[static_cast<size_t>(i)]))) continue;
      others.push_back(scores[static_cast<size_t>(i)]);
    }
    return MeanTieRank(scores[static_cast<size_t>(self)], others);
  };
  for (const CellKey& k : test) {
    report.tail_ranks.push_back(rank(k, true));
    report.head_ranks.push_back(rank(k, false));
  }
  std::vector<double> all = report.head_ranks;
  all.insert(all.end(), report.tail_ranks.begin(), report.tail_ranks.end());
  report.head = SummarizeRanks(report.head_ranks);
  report.tail = SummarizeRanks(report.tail_ranks);
  report.both = SummarizeRanks(all);
  report.mrr = BootstrapMrr(all);
  report.hits10 = BootstrapHits(all, 10);
  return report;
}

ClassReport EvaluateClassification(const Scorer& scorer, std::span<const CellKey> cells,
                                   std::span<const double> labels) {
  std::vector<double> d(cells.size());
  scorer(cells, d);
  ClassReport r;
  r.auc = BootstrapAuc(labels, d);
  for (double l : labels) (l >= 0.5 ? r.positives : r.negatives)++;
  // Accuracy at the best threshold would peek at the labels; use the median
  // of the decision values of the known-positive rate instead: sign at 0.
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  const double cut =
      sorted.empty() ? 0.0 : sorted[std::min(sorted.size() - 1, static_cast<size_t>(r.negatives))];
  r.accuracy = Accuracy(labels, d, cut);
  return r;
}

Scorer PopularityBaseline(const RelationTensor& tensor) {
  auto tail = std::make_shared<std::unordered_map<uint64_t, double>>();
  auto head = std::make_shared<std::unordered_map<uint64_t, double>>();
  for (const Cell& c : tensor.cells()) {
    if (c.score < 0.5) continue;
    (*tail)[PackKey({0, c.key.action, c.key.role})] += 1;
    (*head)[PackKey({c.key.object, c.key.action, 0})] += 1;
  }
  return [tail, head](std::span<const CellKey> cells, std::span<double> out) {
    for (size_t i = 0; i < cells.size(); ++i) {
      auto t = tail->find(PackKey({0, cells[i].action, cells[i].role}));
      auto h = head->find(PackKey({cells[i].object, cells[i].action, 0}));
      out[i] = (t == tail->end() ? 0 : t->second) + (h == head->end() ? 0 : h->second);
    }
  };
}

namespace {
struct ColumnMeans {
  std::unordered_map<uint64_t, std::pair<double, double>> sums;  // (Σ score, count)
  double global = 0.5;
  double Of(int32_t a, int32_t r) const {
    auto it = sums.find(PackKey({0, a, r}));
    return it == sums.end() ? global : it->second.first / it->second.second;
  }
};
std::shared_ptr<ColumnMeans> MeansOf(const RelationTensor& tensor) {
  auto m = std::make_shared<ColumnMeans>();
  double s = 0;
  for (const Cell& c : tensor.cells()) {
    auto& [sum, n] = m->sums[PackKey({0, c.key.action, c.key.role})];
    sum += c.score;
    n += 1;
    s += c.score;
  }
  if (!tensor.cells().empty()) m->global = s / static_cast<double>(tensor.cells().size());
  return m;
}
}  // namespace

Scorer MajorityBaseline(const RelationTensor& tensor) {
  auto means = MeansOf(tensor);
  return [means](std::span<const CellKey> cells, std::span<double> out) {
    for (size_t i = 0; i < cells.size(); ++i) out[i] = means->Of(cells[i].action, cells[i].role);
  };
}

Scorer KnnBaseline(const RelationTensor& tensor, int k) {
  struct State {
    std::shared_ptr<ColumnMeans> means;
    std::unordered_map<uint64_t, double> known;
    std::vector<std::vector<std::pair<double, int32_t>>> neighbours;  // by similarity, desc
    int k = 5;
  };
  auto st = std::make_shared<State>();
  st->means = MeansOf(tensor);
  st->k = std::max(k, 1);
  for (const Cell& c : tensor.cells()) st->known[PackKey(c.key)] = c.score;
  const int32_t no = tensor.objects().size(), nf = tensor.features().size();
  // Standardised feature vectors, then cosine similarity.
  std::vector<std::vector<double>> x(static_cast<size_t>(no),
                                     std::vector<double>(static_cast<size_t>(nf), 0));
  std::vector<double> mean(static_cast<size_t>(nf), 0), sd(static_cast<size_t>(nf), 0);
  for (int32_t o = 0; o < no; ++o) {
    for (auto [f, v] : tensor.FeaturesOf(o)) x[static_cast<size_t>(o)][static_cast<size_t>(f)] = v;
  }
  for (int32_t f = 0; f < nf; ++f) {
    for (int32_t o = 0; o < no; ++o)
      mean[static_cast<size_t>(f)] += x[static_cast<size_t>(o)][static_cast<size_t>(f)] / no;
    for (int32_t o = 0; o < no; ++o) {
      const double d =
          x[static_cast<size_t>(o)][static_cast<size_t>(f)] - mean[static_cast<size_t>(f)];
      sd[static_cast<size_t>(f)] += d * d / no;
    }
  }
  for (auto& row : x) {
    double norm = 0;
    for (int32_t f = 0; f < nf; ++f) {
      const auto fi = static_cast<size_t>(f);
      row[fi] = sd[fi] > 1e-12 ? (row[fi] - mean[fi]) / std::sqrt(sd[fi]) : 0.0;
      norm += row[fi] * row[fi];
    }
    for (auto& v : row) v = norm > 0 ? v / std::sqrt(norm) : 0.0;
  }
  std::vector<char> has_cells(static_cast<size_t>(no), 0);
  for (const Cell& c : tensor.cells()) has_cells[static_cast<size_t>(c.key.object)] = 1;
  st->neighbours.resize(static_cast<size_t>(no));
  for (int32_t o = 0; o < no; ++o) {
    auto& nb = st->neighbours[static_cast<size_t>(o)];
    for (int32_t p = 0; p < no; ++p) {
      if (p == o || !has_cells[static_cast<size_t>(p)]) continue;
      double s = 0;
      for (int32_t f = 0; f < nf; ++f)
        s += x[static_cast<size_t>(o)][static_cast<size_t>(f)] *
             x[static_cast<size_t>(p)][static_cast<size_t>(f)];
      nb.emplace_back(s, p);
    }
    std::sort(nb.begin(), nb.end(), std::greater<>());
  }
  return [st](std::span<const CellKey> cells, std::span<double> out) {
    for (size_t i = 0; i < cells.size(); ++i) {
      const CellKey& c = cells[i];
      double sum = 0, wsum = 0;
      int found = 0;
      for (auto [s, p] : st->neighbours[static_cast<size_t>(c.object)]) {
        auto it = st->known.find(PackKey({p, c.action, c.role}));
        if (it == st->known.end()) continue;
        const double w = std::max(s, 0.0) + 1e-6;
        sum += w * it->second;
        wsum += w;
        if (++found == st->k) break;
      }
      out[i] = found > 0 ? sum / wsum : st->means->Of(c.action, c.role);
    }
  };
}

ValidMetric ScoreValidation(const Scorer& scorer, const Vocabulary& vocabulary,
                            std::span<const CellKey> valid, std::span<const double> labels,
                            const std::unordered_set<uint64_t>& filter) {
  size_t pos = 0;
  for (double l : labels) pos += l >= 0.5;
  if (pos > 0 && pos < labels.size()) {
    std::vector<double> d(valid.size());
    scorer(valid, d);
    return ValidMetric{"auc", RocAuc(labels, d)};
  }
  std::vector<CellKey> positives;
  for (size_t i = 0; i < valid.size(); ++i) {
    if (labels[i] >= 0.5) positives.push_back(valid[i]);
  }
  return ValidMetric{"mrr", EvaluateLinks(scorer, vocabulary, positives, filter).both.mrr};
}

absl::StatusOr<Selection> SelectAndFit(const Learner& learner, const RelationTensor& tensor,
                                       std::span<const NamedCell> valid, const FitOptions& options,
                                       bool group_by_object, int folds,
                                       const RelationTensor* final_tensor) {
  const std::vector<Params> grid = learner.ParamGrid(tensor);
  Selection sel;
  double best = -1;
  size_t done = 0;
  const size_t total = grid.size() + 1;
  auto options_for = [&](const Params& p) {
    FitOptions o;
    o.stop = options.stop;
    o.threads = options.threads;
    o.seed = options.seed;
    o.params = options.params;
    for (const auto& [k, v] : p) o.params[k] = v;
    o.progress = [&, done](double f, std::string_view msg) {
      if (options.progress) {
        options.progress((static_cast<double>(done) + f) / static_cast<double>(total),
                         absl::StrCat(learner.name(), ": ", std::string(msg)));
      }
    };
    return o;
  };
  // Validation data as keys of the tensor's vocabulary.
  Vocabulary vocab{tensor.kind(), tensor.objects().names(), tensor.actions().names(),
                   tensor.roles().names()};
  std::vector<CellKey> valid_keys;
  std::vector<double> valid_labels;
  if (!valid.empty()) {
    ROAR_ASSIGN_OR_RETURN(valid_keys, ToKeys(vocab, valid));
    for (const NamedCell& c : valid) valid_labels.push_back(c.score);
  }
  std::unordered_set<uint64_t> filter = KeysOf(tensor);
  for (const CellKey& k : valid_keys) filter.insert(PackKey(k));
  // Fold of every cell for cross-validation.
  std::vector<int> fold(tensor.cells().size());
  if (valid.empty()) {
    std::mt19937_64 rng(options.seed ^ 0xf01dULL);
    std::vector<int> object_fold(static_cast<size_t>(tensor.objects().size()));
    for (size_t i = 0; i < object_fold.size(); ++i)
      object_fold[i] = static_cast<int>(i % static_cast<size_t>(folds));
    std::shuffle(object_fold.begin(), object_fold.end(), rng);
    for (size_t i = 0; i < fold.size(); ++i) {
      fold[i] = group_by_object ? object_fold[static_cast<size_t>(tensor.cells()[i].key.object)]
                                : static_cast<int>(i % static_cast<size_t>(folds));
    }
    if (!group_by_object) std::shuffle(fold.begin(), fold.end(), rng);
  }
  // Selection compares decisions only; the score mapping is fitted once, on
  // the final model.
  auto select_options = [&](const Params& p) {
    FitOptions o = options_for(p);
    o.params.emplace("calibration", "train");
    return o;
  };
  for (const Params& p : grid) {
    double value = 0;
    std::string metric_name;
    if (!valid.empty()) {
      ROAR_ASSIGN_OR_RETURN(auto model, learner.Fit(tensor, select_options(p)));
      const ValidMetric m =
          ScoreValidation(ScorerOf(*model), vocab, valid_keys, valid_labels, filter);
      value = m.value;
      metric_name = m.name;
    } else {
      int counted = 0;
      for (int f = 0; f < folds; ++f) {
        RelationTensor train = internal::Subset(tensor, [&](size_t i) { return fold[i] != f; });
        std::vector<CellKey> held;
        std::vector<double> labels;
        for (size_t i = 0; i < fold.size(); ++i) {
          if (fold[i] == f) {
            held.push_back(tensor.cells()[i].key);
            labels.push_back(tensor.cells()[i].score);
          }
        }
        if (held.empty() || !internal::CheckTrainable(train).ok()) continue;
        auto model = learner.Fit(train, select_options(p));
        if (model.status().code() == absl::StatusCode::kCancelled) return model.status();
        if (!model.ok()) continue;
        const ValidMetric m = ScoreValidation(ScorerOf(**model), vocab, held, labels, filter);
        if (!std::isfinite(m.value)) continue;
        value += m.value;
        metric_name = m.name;
        ++counted;
      }
      if (counted == 0) continue;
      value /= counted;
    }
    sel.tried.emplace_back(p, value);
    if (value > best) {
      best = value;
      sel.params = p;
      sel.metric = ValidMetric{metric_name, value};
    }
    ++done;
  }
  FitOptions final_options = options_for(sel.params);
  ROAR_ASSIGN_OR_RETURN(sel.model,
                        learner.Fit(final_tensor ? *final_tensor : tensor, final_options));
  return sel;
}

absl::StatusOr<RelationTensor> WithCells(const RelationTensor& tensor,
                                         std::span<const NamedCell> more) {
  RelationTensor t = tensor;
  for (const NamedCell& c : more) {
    ROAR_RETURN_IF_ERROR(t.Add(c.object, c.action, c.role, c.score, c.weight));
  }
  return t;
}

absl::StatusOr<ValidationReport> Validate(const Learner& learner, const RelationTensor& tensor,
                                          const FitOptions& options, double fraction) {
  if (!(fraction > 0 && fraction < 1)) {
    return absl::InvalidArgumentError("the withheld fraction must be in (0, 1)");
  }
  std::mt19937_64 rng(options.seed ^ 0xa11dULL);
  std::bernoulli_distribution withhold(fraction);
  std::vector<char> held(tensor.cells().size(), 0);
  size_t count = 0;
  for (auto& h : held) count += (h = withhold(rng));
  if (count == 0 && !held.empty()) held[0] = 1, count = 1;
  RelationTensor train = internal::Subset(tensor, [&](size_t i) { return !held[i]; });
  ROAR_ASSIGN_OR_RETURN(auto model, learner.Fit(train, options));
  std::vector<CellKey> keys;
  std::vector<double> labels;
  for (size_t i = 0; i < held.size(); ++i) {
    if (held[i]) {
      keys.push_back(tensor.cells()[i].key);
      labels.push_back(tensor.cells()[i].score);
    }
  }
  ValidationReport report;
  report.withheld = count;
  report.metric =
      ScoreValidation(ScorerOf(*model), model->vocabulary(), keys, labels, KeysOf(tensor));
  HeldOutCells h = SampleHeldOut(tensor, held, 20000, options.seed ^ 0xa11dULL);
  report.positives = h.known_positive;
  report.known_negatives = h.known_negative;
  report.unobserved_sampled = h.unobserved_sampled;
  std::vector<double> d(h.keys.size()), p(h.keys.size()), base(h.keys.size());
  model->Decide(h.keys, d);
  const auto rate = BaseRate(train);
  for (size_t i = 0; i < h.keys.size(); ++i) {
    p[i] = model->Calibrate(h.keys[i], d[i]).score;
    base[i] = rate(h.keys[i]);
  }
  report.auc = RocAuc(h.labels, d);
  report.base_auc = RocAuc(h.labels, base);
  report.calibration = MeasureCalibration(p, h.labels, h.weights);
  report.base_calibration = MeasureCalibration(base, h.labels, h.weights);
  return report;
}

}  // namespace roar::learners
