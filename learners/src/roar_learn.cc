// roar-learn: fits, evaluates and applies ROAR's learners on relation CSVs,
// so that anyone can check the published comparisons with their own tools.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "fit_support.h"
#include "roar/common/args.h"
#include "roar/common/command.h"
#include "roar/common/reliability_plot.h"
#include "roar/common/status.h"
#include "roar/learners/calibration.h"
#include "roar/learners/datasets.h"
#include "roar/learners/evaluation.h"
#include "roar/learners/learner.h"
#include "roar/learners/lexicon.h"

namespace {

using roar::learners::CellKey;
using roar::learners::CellTable;
using roar::learners::NamedCell;
using roar::learners::NamedFeature;
using roar::learners::TensorKind;
using Json = nlohmann::ordered_json;

// Errors of every command start with the program's name.
constexpr const char* kProgram = "roar-learn";

// Prints a failure and returns its exit code. roar-learn asks no server: a failure that is
// neither bad input nor a missing file is kExitFailure, never kExitServer.
int Fail(const absl::Status& status) {
  int code = roar::cli::ExitCodeFor(status);
  return roar::cli::FailWith(kProgram, status,
                             code == roar::cli::kExitServer ? roar::cli::kExitFailure : code);
}

// Options every fitting command shares.
struct Common {
  std::string train, valid, features, learner = "best";
  std::string final_fit = "train+valid";
  std::string lexicon = "off", lexicon_dir;
  std::vector<std::string> params;
  int threads = 1;
  int64_t seed = 1;
  bool quiet = false;
};

void AddCommon(roar::cli::ArgParser& p, Common& c) {
  p.Option("train", &c.train, "F", "training cells (CSV)")
      .Option("valid", &c.valid, "F", "validation cells for choosing parameters (CSV)")
      .Option("features", &c.features, "F", "object features: object,feature,value (CSV)")
      .Option("learner", &c.learner, "NAME", "ha, mmr, or best (the better one on validation)")
      .Option("param", &c.params, "K=V,...",
              "fixed learner parameters (skips the parameter search)")
      .Option("final-fit", &c.final_fit, "DATA",
              "what the chosen model is fitted on: train+valid (default: the validation "
              "labels are training data once they have chosen the parameters) or train")
      .Option("lexicon", &c.lexicon, "wordnet|off",
              "add lexical object features from WordNet (hypernyms, parts, lexicographer "
              "file; the learners weigh them by validation); default off")
      .Option("lexicon-dir", &c.lexicon_dir, "DIR",
              "the WordNet database files (default $ROAR_WORDNET_DIR or /usr/share/wordnet)")
      .Option("threads", &c.threads, "N", "worker threads")
      .Option("seed", &c.seed, "N", "seed of every random choice")
      .Flag("quiet", &c.quiet, "no progress lines on stderr");
}

// Progress on stderr, at most every 0.2 s.
roar::learners::ProgressFn Progress(bool quiet) {
  if (quiet) return {};
  auto last = std::make_shared<std::chrono::steady_clock::time_point>();
  return [last](double f, std::string_view msg) {
    const auto now = std::chrono::steady_clock::now();
    if (now - *last < std::chrono::milliseconds(200) && f < 1.0) return;
    *last = now;
    std::cerr << "progress " << std::fixed << std::setprecision(2) << f << " " << msg << "\n";
  };
}

struct Loaded {
  CellTable train, valid;
  std::vector<NamedFeature> features;
};

absl::StatusOr<Loaded> Load(const Common& c) {
  if (c.train.empty()) return absl::InvalidArgumentError("--train is required");
  if (c.threads < 1) return absl::InvalidArgumentError("--threads must be at least 1");
  if (c.final_fit != "train" && c.final_fit != "train+valid") {
    return absl::InvalidArgumentError("--final-fit: expected train or train+valid, got '" +
                                      c.final_fit + "'");
  }
  Loaded l;
  ROAR_ASSIGN_OR_RETURN(l.train, roar::learners::ReadCellsCsv(c.train));
  if (!c.valid.empty()) {
    ROAR_ASSIGN_OR_RETURN(l.valid, roar::learners::ReadCellsCsv(c.valid));
    if (l.valid.kind != l.train.kind) {
      return absl::InvalidArgumentError(c.valid + ": has other columns than " + c.train);
    }
  }
  if (!c.features.empty()) {
    ROAR_ASSIGN_OR_RETURN(l.features, roar::learners::ReadFeaturesCsv(c.features));
  }
  return l;
}

absl::StatusOr<roar::learners::Params> ParseParams(const std::vector<std::string>& list) {
  roar::learners::Params p;
  for (const std::string& kv : list) {
    std::vector<std::string> parts = absl::StrSplit(kv, absl::MaxSplits('=', 1));
    if (parts.size() != 2 || parts[0].empty()) {
      return absl::InvalidArgumentError(absl::StrCat("--param: expected K=V, got '", kv, "'"));
    }
    p[parts[0]] = parts[1];
  }
  return p;
}

// One learner's fitted model with what was chosen.
struct Fitted {
  std::string learner;
  roar::learners::Params params;
  std::string metric_name;
  double metric = NAN;
  double seconds = 0;
  std::unique_ptr<roar::learners::Model> model;
};

// With --lexicon wordnet, the lexical features of every object of the
// tensor (names WordNet does not know are listed on stderr).
absl::Status ApplyLexicon(const Common& c, roar::learners::RelationTensor* tensor) {
  if (c.lexicon == "off") return absl::OkStatus();
  if (c.lexicon != "wordnet") {
    return absl::InvalidArgumentError("--lexicon: expected wordnet or off, got '" + c.lexicon +
                                      "'");
  }
  const std::string dir =
      c.lexicon_dir.empty() ? roar::learners::Lexicon::DefaultDir() : c.lexicon_dir;
  ROAR_ASSIGN_OR_RETURN(auto lexicon, roar::learners::Lexicon::Open(dir));
  ROAR_ASSIGN_OR_RETURN(auto report, roar::learners::AddLexicalFeatures(*lexicon, tensor));
  if (!c.quiet) {
    std::cerr << "lexicon: " << report.entries.size() - report.unknown.size() << " of "
              << report.entries.size() << " objects found in WordNet";
    if (!report.unknown.empty()) {
      std::cerr << "; unknown: " << absl::StrJoin(report.unknown, ", ");
    }
    std::cerr << "\n";
  }
  return absl::OkStatus();
}

// The tensor the chosen models are fitted on: train, plus the validation
// cells unless --final-fit train.
absl::StatusOr<roar::learners::RelationTensor> FinalTensor(
    const Common& c, const roar::learners::RelationTensor& train,
    const std::vector<NamedCell>& valid) {
  if (c.final_fit == "train" || valid.empty()) return train;
  return roar::learners::WithCells(train, valid);
}

// Fits the named learner (or both for "best"), choosing parameters on valid
// or by cross-validation unless --param fixes them; the chosen model is
// fitted on `final_tensor`.
absl::StatusOr<std::vector<Fitted>> FitAll(const Common& c, const roar::learners::RelationTensor& t,
                                           const std::vector<NamedCell>& valid,
                                           const roar::learners::RelationTensor& final_tensor,
                                           bool group_by_object, bool scores_matter) {
  std::vector<std::string> names;
  if (c.learner == "best") {
    names = {"ha", "mmr"};
  } else {
    names = {c.learner};
  }
  ROAR_ASSIGN_OR_RETURN(auto fixed, ParseParams(c.params));
  std::vector<Fitted> out;
  for (const std::string& name : names) {
    ROAR_ASSIGN_OR_RETURN(auto learner, roar::learners::MakeLearner(name));
    roar::learners::FitOptions options;
    options.threads = c.threads;
    options.seed = static_cast<uint64_t>(c.seed);
    options.progress = Progress(c.quiet);
    options.params = fixed;
    // Metrics only rank decisions; the score mapping (one more fit) is for
    // models that are kept.
    if (!scores_matter) options.params.emplace("calibration", "train");
    const auto start = std::chrono::steady_clock::now();
    Fitted f;
    f.learner = name;
    if (!fixed.empty()) {
      ROAR_ASSIGN_OR_RETURN(f.model, learner->Fit(final_tensor, options));
      f.params = f.model->params();
    } else {
      ROAR_ASSIGN_OR_RETURN(
          auto sel, roar::learners::SelectAndFit(*learner, t, valid, options, group_by_object,
                                                 /*folds=*/3, &final_tensor));
      f.params = sel.model->params();
      f.metric_name = sel.metric.name;
      f.metric = sel.metric.value;
      f.model = std::move(sel.model);
    }
    f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    out.push_back(std::move(f));
  }
  return out;
}

std::string ParamsText(const roar::learners::Params& p) {
  std::string s;
  for (const auto& [k, v] : p) absl::StrAppend(&s, s.empty() ? "" : ",", k, "=", v);
  return s;
}

Json IntervalJson(const roar::learners::Interval& i) {
  return Json{{"value", i.value}, {"low", i.low}, {"high", i.high}};
}

Json SummaryJson(const roar::learners::RankingSummary& s) {
  return Json{{"mrr", s.mrr},       {"hits1", s.hits1},         {"hits3", s.hits3},
              {"hits10", s.hits10}, {"mean_rank", s.mean_rank}, {"count", s.count}};
}

std::string Fmt(double v) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << v;
  return s.str();
}

// The held-out cells a fitted model's probabilities are judged on: the
// labelled test cells for classification; for link prediction, every
// candidate cell of the filtered rankings ((o, a, ?) and (?, a, r) of each
// test cell) that the final fit did not see, holding if it is a test,
// validation or filter cell.
struct JudgedCells {
  std::vector<CellKey> keys;
  std::vector<double> labels;
};
JudgedCells CellsToJudge(const roar::learners::RelationTensor& fitted,
                         const roar::learners::Vocabulary& vocab, std::span<const CellKey> test,
                         std::span<const double> test_labels,
                         const std::unordered_set<uint64_t>& truth, bool classify) {
  JudgedCells j;
  if (classify) {
    j.keys.assign(test.begin(), test.end());
    j.labels.assign(test_labels.begin(), test_labels.end());
    return j;
  }
  std::unordered_set<uint64_t> seen;
  auto add = [&](const CellKey& k) {
    if (fitted.Find(k) != nullptr || !seen.insert(roar::learners::PackKey(k)).second) return;
    j.keys.push_back(k);
    j.labels.push_back(truth.contains(roar::learners::PackKey(k)) ? 1.0 : 0.0);
  };
  for (const CellKey& t : test) {
    for (int32_t r = 0; r < static_cast<int32_t>(vocab.roles.size()); ++r) add({t.object, t.action, r});
    for (int32_t o = 0; o < static_cast<int32_t>(vocab.objects.size()); ++o) add({o, t.action, t.role});
  }
  return j;
}

Json CalibrationJson(const roar::learners::CalibrationReport& r) {
  Json bins = Json::array();
  for (const auto& b : r.bins) {
    bins.push_back(Json{{"lower", b.lower},
                        {"upper", b.upper},
                        {"mean_predicted", b.mean_predicted},
                        {"observed_rate", b.observed_rate},
                        {"weight", b.weight},
                        {"count", b.count}});
  }
  return Json{{"log_loss", r.log_loss}, {"brier", r.brier}, {"ece", r.ece},
              {"cells", r.cells},       {"positives", r.positive_weight}, {"bins", bins}};
}

roar::common::ReliabilitySeries SeriesOf(const std::string& label,
                                         const roar::learners::CalibrationReport& r) {
  return roar::common::ReliabilitySeries{label, r.bins, r.ece};
}

int CmdEval(std::span<const std::string> args) {
  Common c;
  std::string test, filter, plot;
  bool json = false;
  roar::cli::ArgParser p("roar-learn eval",
                         "--train F [--valid F] --test F [--filter GT] [--features F] "
                         "[--learner ha|mmr|best] [--plot FILE.png] [--json]",
                         "Fits on train (parameters chosen on valid, or by cross-validation on "
                         "train) and evaluates on test: filtered MRR/Hits@k for positive-only "
                         "test cells, ROC AUC for labelled ones, next to baselines; and the "
                         "calibration of each model's probabilities (log-loss, Brier score, "
                         "ECE, next to the per-column base rate's) on the held-out cells: the "
                         "labelled test cells, or every candidate cell of the filtered rankings "
                         "the final fit did not see (holding if in test, valid or filter).");
  AddCommon(p, c);
  p.Option("test", &test, "F", "test cells (CSV)")
      .Option("filter", &filter, "F", "further true cells to filter from rankings (CSV)")
      .Option("plot", &plot, "FILE.png", "draw the reliability diagram of the held-out cells")
      .Flag("json", &json, "print JSON instead of a table");
  if (auto done = p.ParseOrExit(args, kProgram)) return *done;
  if (test.empty()) return Fail(absl::InvalidArgumentError("--test is required"));
  const auto start = std::chrono::steady_clock::now();
  auto loaded = Load(c);
  if (!loaded.ok()) return Fail(loaded.status());
  auto test_table = roar::learners::ReadCellsCsv(test);
  if (!test_table.ok()) return Fail(test_table.status());
  if (test_table->kind != loaded->train.kind) {
    return Fail(absl::InvalidArgumentError(test + ": has other columns than " + c.train));
  }
  CellTable filter_table;
  if (!filter.empty()) {
    auto f = roar::learners::ReadCellsCsv(filter);
    if (!f.ok()) return Fail(f.status());
    filter_table = std::move(*f);
  }
  std::vector<NamedCell> extra = loaded->valid.cells;
  extra.insert(extra.end(), test_table->cells.begin(), test_table->cells.end());
  extra.insert(extra.end(), filter_table.cells.begin(), filter_table.cells.end());
  auto tensor =
      roar::learners::BuildTensor(loaded->train.kind, loaded->train.cells, loaded->features, extra);
  if (!tensor.ok()) return Fail(tensor.status());
  if (absl::Status s = ApplyLexicon(c, &*tensor); !s.ok()) return Fail(s);
  // Novel test objects (none of their cells in train): cross-validate by object.
  std::set<std::string> train_objects;
  for (const auto& cell : loaded->train.cells) train_objects.insert(cell.object);
  bool novel = true;
  for (const auto& cell : test_table->cells) novel = novel && !train_objects.contains(cell.object);

  auto final_tensor = FinalTensor(c, *tensor, loaded->valid.cells);
  if (!final_tensor.ok()) return Fail(final_tensor.status());
  auto fitted =
      FitAll(c, *tensor, loaded->valid.cells, *final_tensor, novel, /*scores_matter=*/true);
  if (!fitted.ok()) return Fail(fitted.status());
  const roar::learners::Vocabulary vocab{tensor->kind(), tensor->objects().names(),
                                         tensor->actions().names(), tensor->roles().names()};
  auto keys = roar::learners::ToKeys(vocab, test_table->cells);
  if (!keys.ok()) return Fail(keys.status());
  std::vector<double> labels;
  size_t positives = 0;
  for (const auto& cell : test_table->cells) {
    labels.push_back(cell.score);
    positives += cell.score >= 0.5;
  }
  const bool classify = positives > 0 && positives < labels.size();
  // "best": the learner with the better validation metric is reported first.
  if (fitted->size() == 2 && (*fitted)[1].metric > (*fitted)[0].metric) {
    std::swap((*fitted)[0], (*fitted)[1]);
  }

  std::vector<std::pair<std::string, roar::learners::Scorer>> scorers;
  for (const auto& f : *fitted) scorers.emplace_back(f.learner, roar::learners::ScorerOf(*f.model));
  if (classify) {
    // Baselines see the same cells as the final fits.
    scorers.emplace_back("majority", roar::learners::MajorityBaseline(*final_tensor));
    if (!loaded->features.empty()) {
      scorers.emplace_back("knn", roar::learners::KnnBaseline(*final_tensor, 5));
    }
  } else {
    scorers.emplace_back("popularity", roar::learners::PopularityBaseline(*final_tensor));
  }
  std::unordered_set<uint64_t> filter_keys;
  for (const auto* table : {&loaded->train, &loaded->valid, &*test_table, &filter_table}) {
    auto k = roar::learners::ToKeys(vocab, table->cells);
    if (!k.ok()) return Fail(k.status());
    for (const CellKey& key : *k) filter_keys.insert(roar::learners::PackKey(key));
  }
  // Calibration on the held-out cells: each model, then the base rate.
  const JudgedCells judged =
      CellsToJudge(*final_tensor, vocab, *keys, labels, filter_keys, classify);
  const std::vector<double> ones(judged.keys.size(), 1.0);
  std::vector<roar::learners::CalibrationReport> calibration;
  for (const auto& f : *fitted) {
    std::vector<roar::learners::Prediction> preds(judged.keys.size());
    f.model->Predict(judged.keys, preds);
    std::vector<double> prob(preds.size());
    for (size_t i = 0; i < preds.size(); ++i) prob[i] = preds[i].score;
    calibration.push_back(roar::learners::MeasureCalibration(prob, judged.labels, ones));
  }
  {
    const auto rate = roar::learners::BaseRate(*final_tensor);
    std::vector<double> prob(judged.keys.size());
    for (size_t i = 0; i < prob.size(); ++i) prob[i] = rate(judged.keys[i]);
    calibration.push_back(roar::learners::MeasureCalibration(prob, judged.labels, ones));
  }
  if (!plot.empty()) {
    roar::common::ReliabilityPlot diagram;
    diagram.title = absl::StrCat("held-out cells of ", test, " (", judged.keys.size(), ")");
    for (size_t i = 0; i < fitted->size(); ++i) {
      diagram.series.push_back(SeriesOf((*fitted)[i].learner, calibration[i]));
    }
    diagram.series.push_back(SeriesOf("base rate", calibration.back()));
    if (absl::Status s = roar::common::WriteReliabilityPng(diagram, plot); !s.ok()) return Fail(s);
  }
  Json out = Json::object();
  out["task"] = classify ? "classification" : "link_prediction";
  out["train_cells"] = loaded->train.cells.size();
  out["final_fit_cells"] = final_tensor->cells().size();
  out["test_cells"] = test_table->cells.size();
  Json results = Json::array();
  for (size_t i = 0; i < scorers.size(); ++i) {
    Json r{{"name", scorers[i].first}};
    if (i < fitted->size()) {
      const Fitted& f = (*fitted)[i];
      r["params"] = f.params;
      if (!f.metric_name.empty()) r["valid_" + f.metric_name] = f.metric;
      r["fit_seconds"] = f.seconds;
      r["calibration"] = CalibrationJson(calibration[i]);
    }
    if (classify) {
      auto report = roar::learners::EvaluateClassification(scorers[i].second, *keys, labels);
      r["auc"] = IntervalJson(report.auc);
      r["accuracy"] = report.accuracy;
    } else {
      auto report = roar::learners::EvaluateLinks(scorers[i].second, vocab, *keys, filter_keys);
      r["head"] = SummaryJson(report.head);
      r["tail"] = SummaryJson(report.tail);
      r["mean"] = SummaryJson(report.both);
      r["mrr"] = IntervalJson(report.mrr);
      r["hits10"] = IntervalJson(report.hits10);
      // MRR per action (relation), both directions.
      std::map<std::string, std::pair<double, int>> by_action;
      for (size_t j = 0; j < keys->size(); ++j) {
        auto& [sum, n] = by_action[vocab.actions[static_cast<size_t>((*keys)[j].action)]];
        sum += 1.0 / report.head_ranks[j] + 1.0 / report.tail_ranks[j];
        n += 2;
      }
      Json per = Json::object();
      for (const auto& [name, v] : by_action)
        per[name] = Json{{"mrr", v.first / v.second}, {"count", v.second / 2}};
      r["by_action"] = per;
    }
    results.push_back(r);
  }
  out["results"] = results;
  out["base_rate_calibration"] = CalibrationJson(calibration.back());
  out["calibration_cells"] = judged.keys.size();
  out["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (json) {
    // Names are UTF-8 (the CSV reader refuses other bytes); should anything
    // else slip through, it is replaced (U+FFFD) rather than abort the dump.
    std::cout << out.dump(2, ' ', false, Json::error_handler_t::replace) << "\n";
    return roar::cli::kExitOk;
  }
  if (classify) {
    std::cout << "name        AUC [95% CI]             accuracy  params\n";
    for (const auto& r : results) {
      std::cout << std::left << std::setw(12) << r["name"].get<std::string>()
                << Fmt(r["auc"]["value"]) << " [" << Fmt(r["auc"]["low"]) << ", "
                << Fmt(r["auc"]["high"]) << "]    " << Fmt(r["accuracy"]) << "     "
                << (r.contains("params") ? ParamsText(r["params"]) : "") << "\n";
    }
  } else {
    std::cout << "name        MRR [95% CI]             Hits@1 Hits@3 Hits@10 MR      head MRR "
                 "tail MRR  params\n";
    for (const auto& r : results) {
      const auto& m = r["mean"];
      std::cout << std::left << std::setw(12) << r["name"].get<std::string>()
                << Fmt(r["mrr"]["value"]) << " [" << Fmt(r["mrr"]["low"]) << ", "
                << Fmt(r["mrr"]["high"]) << "]    " << Fmt(m["hits1"]) << "  " << Fmt(m["hits3"])
                << "  " << Fmt(m["hits10"]) << "   " << std::setw(7) << Fmt(m["mean_rank"]) << " "
                << Fmt(r["head"]["mrr"]) << "    " << Fmt(r["tail"]["mrr"]) << "     "
                << (r.contains("params") ? ParamsText(r["params"]) : "") << "\n";
    }
  }
  std::cout << "calibration on " << judged.keys.size() << " held-out cells ("
            << Fmt(calibration.back().positive_weight) << " holding):\n"
            << "name        log-loss  Brier   ECE\n";
  auto calibration_row = [&](const std::string& name, const roar::learners::CalibrationReport& r) {
    std::cout << std::left << std::setw(12) << name << Fmt(r.log_loss) << "     " << Fmt(r.brier)
              << "   " << Fmt(r.ece) << "\n";
  };
  for (size_t i = 0; i < fitted->size(); ++i) calibration_row((*fitted)[i].learner, calibration[i]);
  calibration_row("base rate", calibration.back());
  if (!plot.empty()) std::cout << "reliability diagram: " << plot << "\n";
  std::cout << "final fits on " << (loaded->valid.cells.empty() ? "train" : c.final_fit) << " ("
            << final_tensor->cells().size() << " cells); total " << Fmt(out["seconds"]) << " s\n";
  return roar::cli::kExitOk;
}

int CmdFit(std::span<const std::string> args) {
  Common c;
  std::string out_path;
  roar::cli::ArgParser p("roar-learn fit", "--train F --out MODEL [--learner ha|mmr|best]",
                         "Fits a learner on train and writes the model file.");
  AddCommon(p, c);
  p.Option("out", &out_path, "MODEL", "model file to write");
  if (auto done = p.ParseOrExit(args, kProgram)) return *done;
  if (out_path.empty()) return Fail(absl::InvalidArgumentError("--out is required"));
  auto loaded = Load(c);
  if (!loaded.ok()) return Fail(loaded.status());
  auto tensor = roar::learners::BuildTensor(loaded->train.kind, loaded->train.cells,
                                            loaded->features, loaded->valid.cells);
  if (!tensor.ok()) return Fail(tensor.status());
  if (absl::Status s = ApplyLexicon(c, &*tensor); !s.ok()) return Fail(s);
  auto final_tensor = FinalTensor(c, *tensor, loaded->valid.cells);
  if (!final_tensor.ok()) return Fail(final_tensor.status());
  auto fitted =
      FitAll(c, *tensor, loaded->valid.cells, *final_tensor, false, /*scores_matter=*/true);
  if (!fitted.ok()) return Fail(fitted.status());
  size_t best = 0;
  for (size_t i = 1; i < fitted->size(); ++i) {
    if ((*fitted)[i].metric > (*fitted)[best].metric) best = i;
  }
  const Fitted& f = (*fitted)[best];
  if (auto s = f.model->Save(out_path); !s.ok()) return Fail(s);
  std::cout << "wrote " << out_path << ": learner " << f.learner << " (" << ParamsText(f.params)
            << ")";
  if (!f.metric_name.empty()) std::cout << ", validation " << f.metric_name << " " << Fmt(f.metric);
  std::cout << "\n";
  return roar::cli::kExitOk;
}

int CmdPredict(std::span<const std::string> args) {
  std::string model_path, cells_path, out_path;
  roar::cli::ArgParser p("roar-learn predict", "--model MODEL --cells F [--out F]",
                         "Writes object,action,role,score,confidence for every requested cell.");
  p.Option("model", &model_path, "MODEL", "model file from roar-learn fit")
      .Option("cells", &cells_path, "F", "cells to score (CSV, any score column is ignored)")
      .Option("out", &out_path, "F", "output CSV (default: standard output)");
  if (auto done = p.ParseOrExit(args, kProgram)) return *done;
  if (model_path.empty() || cells_path.empty()) {
    return Fail(absl::InvalidArgumentError("--model and --cells are required"));
  }
  auto model = roar::learners::LoadModelFile(model_path);
  if (!model.ok()) return Fail(model.status());
  auto table = roar::learners::ReadCellsCsv(cells_path);
  if (!table.ok()) return Fail(table.status());
  // The name maps once (per cell they cost a pass over the vocabulary).
  const roar::learners::VocabularyIndex index((*model)->vocabulary());
  std::vector<CellKey> keys;
  keys.reserve(table->cells.size());
  for (size_t i = 0; i < table->cells.size(); ++i) {
    auto k = index.Find(table->cells[i]);
    if (!k.ok()) {
      return Fail(absl::NotFoundError(
          absl::StrCat(cells_path, ": cell ", i + 1, ": ", k.status().message())));
    }
    keys.push_back(*k);
  }
  std::vector<roar::learners::Prediction> preds(keys.size());
  (*model)->Predict(keys, preds);
  std::ofstream file;
  if (!out_path.empty()) {
    file.open(out_path);
    if (!file) return Fail(absl::PermissionDeniedError("cannot write " + out_path));
  }
  std::ostream& out = out_path.empty() ? std::cout : file;
  const bool graph = (*model)->vocabulary().kind == TensorKind::kGraph;
  out << (graph ? "head,relation,tail" : "object,action,role") << ",score,confidence\n";
  // Shortest text that reads back as the same double: no false ties for an
  // external evaluator.
  auto exact = [](double v) {
    char buf[32];
    auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, ec == std::errc() ? end : buf);
  };
  for (size_t i = 0; i < keys.size(); ++i) {
    const auto& cell = table->cells[i];
    out << cell.object << "," << cell.action << "," << cell.role << "," << exact(preds[i].score)
        << "," << exact(preds[i].confidence) << "\n";
  }
  return roar::cli::kExitOk;
}

// One held-out object's result.
struct HeldOutObject {
  std::string name;
  size_t positives = 0, candidates = 0;
  double auc_with = NAN, auc_without = NAN;
};

int CmdHoldout(std::span<const std::string> args) {
  Common c;
  c.learner = "mmr";
  c.lexicon = "wordnet";
  int64_t max_objects = 0, min_positives = 2;
  bool json = false;
  roar::cli::ArgParser p(
      "roar-learn holdout", "--train F [--features F] [--learner ha|mmr] [--objects N] [--json]",
      "Leave objects out: for each object, every cell of it is removed, the learner is fitted on "
      "the rest (its name and features stay), and every candidate cell of the object is scored "
      "- each (action, role) column, or in a graph each (relation, tail) - its known holding "
      "cells against the rest. Reports each object's ROC AUC with the lexicon and without it "
      "(lexicon_weight=0: the object is known by nothing, so the columns' base rates rank "
      "it), and the mean over objects with its bootstrap interval. Parameters are the learner's "
      "defaults and --param (no search per object).");
  AddCommon(p, c);
  p.Option("objects", &max_objects, "N",
           "at most N objects, a seeded sample (default 0: every object)")
      .Option("min-positives", &min_positives, "K",
              "only objects with at least K holding cells (default 2)")
      .Flag("json", &json, "print JSON instead of a table");
  if (auto done = p.ParseOrExit(args, kProgram)) return *done;
  if (c.learner == "best") {
    return Fail(absl::InvalidArgumentError("--learner: holdout takes ha or mmr, not best"));
  }
  if (max_objects < 0 || min_positives < 1) {
    return Fail(absl::InvalidArgumentError("--objects must be >= 0 and --min-positives >= 1"));
  }
  auto loaded = Load(c);
  if (!loaded.ok()) return Fail(loaded.status());
  auto tensor = roar::learners::BuildTensor(loaded->train.kind, loaded->train.cells,
                                            loaded->features, loaded->valid.cells);
  if (!tensor.ok()) return Fail(tensor.status());
  if (c.lexicon == "off") {
    return Fail(absl::InvalidArgumentError("--lexicon: holdout compares with and without it; "
                                           "give wordnet"));
  }
  if (absl::Status s = ApplyLexicon(c, &*tensor); !s.ok()) return Fail(s);
  auto learner = roar::learners::MakeLearner(c.learner);
  if (!learner.ok()) return Fail(learner.status());
  auto fixed = ParseParams(c.params);
  if (!fixed.ok()) return Fail(fixed.status());
  if (!fixed->contains("lexicon_weight")) (*fixed)["lexicon_weight"] = "3";
  if (absl::Status s = (*learner)->CheckParams(*fixed); !s.ok()) return Fail(s);

  // The candidate columns: every (action, role) with a known cell.
  std::set<std::pair<int32_t, int32_t>> columns;
  std::vector<std::vector<size_t>> cells_of(static_cast<size_t>(tensor->objects().size()));
  for (size_t i = 0; i < tensor->cells().size(); ++i) {
    const auto& cell = tensor->cells()[i];
    columns.emplace(cell.key.action, cell.key.role);
    cells_of[static_cast<size_t>(cell.key.object)].push_back(i);
  }
  std::vector<int32_t> objects;
  for (int32_t o = 0; o < tensor->objects().size(); ++o) {
    size_t positives = 0;
    for (size_t i : cells_of[static_cast<size_t>(o)]) positives += tensor->cells()[i].score >= 0.5;
    if (static_cast<int64_t>(positives) >= min_positives) objects.push_back(o);
  }
  if (max_objects > 0 && static_cast<int64_t>(objects.size()) > max_objects) {
    std::mt19937_64 rng(static_cast<uint64_t>(c.seed));
    std::shuffle(objects.begin(), objects.end(), rng);
    objects.resize(static_cast<size_t>(max_objects));
    std::sort(objects.begin(), objects.end());
  }
  if (objects.empty()) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("no object has ", min_positives, " holding cells to hold out")));
  }
  const auto start = std::chrono::steady_clock::now();
  std::vector<HeldOutObject> results;
  for (size_t n = 0; n < objects.size(); ++n) {
    const int32_t o = objects[n];
    HeldOutObject r;
    r.name = tensor->objects().Name(o);
    if (!c.quiet) {
      std::cerr << "progress " << std::fixed << std::setprecision(2)
                << static_cast<double>(n) / static_cast<double>(objects.size()) << " " << r.name
                << "\n";
    }
    const auto rest = roar::learners::internal::Subset(
        *tensor, [&](size_t i) { return tensor->cells()[i].key.object != o; });
    std::vector<CellKey> keys;
    std::vector<double> labels;
    for (const auto& [action, role] : columns) {
      const CellKey key{o, action, role};
      const auto* known = tensor->Find(key);
      keys.push_back(key);
      labels.push_back(known != nullptr && known->score >= 0.5 ? 1.0 : 0.0);
      r.positives += labels.back() > 0;
    }
    r.candidates = keys.size();
    for (const char* weight : {"with", "without"}) {
      roar::learners::FitOptions options;
      options.threads = c.threads;
      options.seed = static_cast<uint64_t>(c.seed);
      options.params = *fixed;
      if (std::string_view(weight) == "without") options.params["lexicon_weight"] = "0";
      // Only the ranking matters: no held-out score mapping.
      options.params.emplace("calibration", "train");
      auto model = (*learner)->Fit(rest, options);
      if (!model.ok()) {
        return Fail(absl::Status(model.status().code(),
                                 absl::StrCat("holding out ", r.name, ": ",
                                              model.status().message())));
      }
      std::vector<double> decisions(keys.size());
      (*model)->Decide(keys, decisions);
      const double auc = roar::learners::RocAuc(labels, decisions);
      (std::string_view(weight) == "with" ? r.auc_with : r.auc_without) = auc;
    }
    results.push_back(std::move(r));
  }
  // Means over the objects with both classes, with bootstrap intervals.
  std::vector<const HeldOutObject*> scored;
  for (const auto& r : results) {
    if (!std::isnan(r.auc_with) && !std::isnan(r.auc_without)) scored.push_back(&r);
  }
  const auto mean_of = [&](bool with) {
    return roar::learners::Bootstrap(scored.size(), [&](std::span<const size_t> idx) {
      double sum = 0;
      for (size_t i : idx) sum += with ? scored[i]->auc_with : scored[i]->auc_without;
      return idx.empty() ? NAN : sum / static_cast<double>(idx.size());
    });
  };
  const roar::learners::Interval with = mean_of(true), without = mean_of(false);
  size_t better = 0;
  for (const auto* r : scored) better += r->auc_with > r->auc_without;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (json) {
    Json out = Json::object();
    out["learner"] = c.learner;
    out["params"] = *fixed;
    Json per = Json::array();
    for (const auto& r : results) {
      per.push_back(Json{{"object", r.name},
                         {"positives", r.positives},
                         {"candidates", r.candidates},
                         {"auc_lexicon", std::isnan(r.auc_with) ? Json() : Json(r.auc_with)},
                         {"auc_without", std::isnan(r.auc_without) ? Json() : Json(r.auc_without)}});
    }
    out["objects"] = per;
    out["mean_auc_lexicon"] = IntervalJson(with);
    out["mean_auc_without"] = IntervalJson(without);
    out["lexicon_better"] = better;
    out["scored_objects"] = scored.size();
    out["seconds"] = seconds;
    std::cout << out.dump(2, ' ', false, Json::error_handler_t::replace) << "\n";
    return roar::cli::kExitOk;
  }
  std::cout << "object                     holding/candidates  AUC lexicon  AUC without\n";
  for (const auto& r : results) {
    std::cout << std::left << std::setw(27) << r.name << std::setw(20)
              << absl::StrCat(r.positives, "/", r.candidates) << std::setw(13) << Fmt(r.auc_with)
              << Fmt(r.auc_without) << "\n";
  }
  std::cout << "mean over " << scored.size() << " objects: lexicon " << Fmt(with.value) << " ["
            << Fmt(with.low) << ", " << Fmt(with.high) << "], without " << Fmt(without.value)
            << " [" << Fmt(without.low) << ", " << Fmt(without.high) << "]; lexicon better for "
            << better << "; " << c.learner << " " << ParamsText(*fixed) << "; "
            << Fmt(seconds) << " s\n";
  return roar::cli::kExitOk;
}

int CmdForbes(std::span<const std::string> args) {
  std::string data, out_dir;
  roar::cli::ArgParser p("roar-learn forbes", "--data DIR --out DIR",
                         "Turns the situated part of Forbes et al. (2019) into train.csv, "
                         "test.csv and features.csv for roar-learn eval.");
  p.Option("data", &data, "DIR",
           "directory with object_splits.csv, "
           "situated-affordances-sampled.csv, situated-properties.csv")
      .Option("out", &out_dir, "DIR", "directory to write the CSVs to");
  if (auto done = p.ParseOrExit(args, kProgram)) return *done;
  if (data.empty() || out_dir.empty()) {
    return Fail(absl::InvalidArgumentError("--data and --out are required"));
  }
  auto forbes = roar::learners::LoadForbesSituated(data);
  if (!forbes.ok()) return Fail(forbes.status());
  auto write = [&](const std::string& name, const std::vector<NamedCell>& cells) {
    std::ofstream f(out_dir + "/" + name);
    f << "object,action,preposition,score,weight\n";
    for (const auto& c : cells) {
      f << c.object << "," << c.action << "," << c.role << "," << c.score << "," << c.weight
        << "\n";
    }
    return static_cast<bool>(f);
  };
  std::ofstream feat(out_dir + "/features.csv");
  feat << "object,feature,value\n";
  for (const auto& f : forbes->features)
    feat << f.object << "," << f.feature << "," << f.value << "\n";
  if (!write("train.csv", forbes->train) || !write("test.csv", forbes->test) || !feat) {
    return Fail(absl::PermissionDeniedError("cannot write to " + out_dir));
  }
  std::cout << "train " << forbes->train.size() << " cells (" << forbes->train_objects.size()
            << " objects), test " << forbes->test.size() << " cells ("
            << forbes->test_objects.size() << " objects, " << forbes->ties
            << " tied pairs left out), " << forbes->features.size() << " feature values\n";
  return roar::cli::kExitOk;
}

const roar::cli::CommandRegistrar kEval("eval", "fit on train, evaluate on test next to baselines",
                                        &CmdEval);
const roar::cli::CommandRegistrar kFit("fit", "fit and write a model file", &CmdFit);
const roar::cli::CommandRegistrar kPredict("predict", "score requested cells with a model file",
                                           &CmdPredict);
const roar::cli::CommandRegistrar kHoldout("holdout",
                                           "leave objects out: their affordances from the lexicon",
                                           &CmdHoldout);
const roar::cli::CommandRegistrar kForbes("forbes",
                                          "convert Forbes et al. (2019) situated data to CSVs",
                                          &CmdForbes);

}  // namespace

int main(int argc, char** argv) {
  return roar::cli::RunCommandLine(
      {.name = "roar-learn",
       .usage = "COMMAND [options]",
       .summary =
           "Fits, evaluates and applies ROAR's relation learners (ha: homogeneity analysis,\n"
           "mmr: tensor max-margin) on relation CSVs.",
       .epilog = "Run 'roar-learn COMMAND --help' for a command's options."},
      argc, argv);
}
