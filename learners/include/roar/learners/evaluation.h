// Reading relation CSVs, baselines, link-prediction and classification
// evaluation, hyper-parameter selection and the withhold-and-refit validation
// the server uses before promoting a model.
#pragma once

#include <functional>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/learners/calibration.h"
#include "roar/learners/learner.h"
#include "roar/learners/metrics.h"
#include "roar/learners/tensor.h"

namespace roar::learners {

// One labelled cell by name.
struct NamedCell {
  std::string object, action, role;
  double score = 1.0;
  double weight = 1.0;
};

// The rows of a relation CSV. `head,relation,tail` files are kGraph;
// `object,action,preposition|role[,score][,weight]` files are kAffordance
// (other columns, e.g. `predicate`, are ignored).
struct CellTable {
  TensorKind kind = TensorKind::kAffordance;
  std::vector<NamedCell> cells;
};

// Reads a relation CSV; errors name file, line and what was expected.
absl::StatusOr<CellTable> ReadCellsCsv(const std::string& path);
// Reads a CSV text (as ReadCellsCsv; `name` is used in errors).
absl::StatusOr<CellTable> ParseCellsCsv(std::string_view text, const std::string& name);

// One object feature.
struct NamedFeature {
  std::string object, feature;
  double value = 0.0;
};
// Reads `object,feature,value` rows.
absl::StatusOr<std::vector<NamedFeature>> ReadFeaturesCsv(const std::string& path);

// Builds a tensor from cells and features. Entities of `extra` (e.g. test
// cells) are added to the dictionaries without adding the cells.
absl::StatusOr<RelationTensor> BuildTensor(TensorKind kind, std::span<const NamedCell> cells,
                                           std::span<const NamedFeature> features = {},
                                           std::span<const NamedCell> extra = {});

// The name → id maps of a vocabulary, built once, so that turning n cells
// into keys costs O(n), not O(n × entities).
class VocabularyIndex {
 public:
  explicit VocabularyIndex(const Vocabulary& vocabulary);
  // The key of a named cell; NOT_FOUND names the unknown entity.
  absl::StatusOr<CellKey> Find(const NamedCell& cell) const;

 private:
  std::unordered_map<std::string, int32_t> objects_, actions_, roles_;
};

// Maps named cells to ids of `vocabulary`; NOT_FOUND names an unknown entity.
absl::StatusOr<std::vector<CellKey>> ToKeys(const Vocabulary& vocabulary,
                                            std::span<const NamedCell> cells);

// Raw decision values for cells (larger = more likely to hold).
using Scorer = std::function<void(std::span<const CellKey>, std::span<double>)>;
// A model as a Scorer.
Scorer ScorerOf(const Model& model);

// Link prediction: for every test cell rank the true role among all roles for
// (o, a, ?) ("tail") and the true object among all objects for (?, a, r)
// ("head"), skipping every other cell in `filter`; ties take their mean rank.
struct LinkReport {
  std::vector<double> head_ranks, tail_ranks;
  RankingSummary head, tail, both;
  Interval mrr, hits10;  // over both directions
};
LinkReport EvaluateLinks(const Scorer& scorer, const Vocabulary& vocabulary,
                         std::span<const CellKey> test, const std::unordered_set<uint64_t>& filter);

// Classification of labelled cells (label = score >= 0.5).
struct ClassReport {
  Interval auc;
  double accuracy = 0.0;
  size_t positives = 0, negatives = 0;
};
ClassReport EvaluateClassification(const Scorer& scorer, std::span<const CellKey> cells,
                                   std::span<const double> labels);

// Baselines. Per-relation popularity: how often (a, r) and (o, a) occur in
// the tensor's positive cells.
Scorer PopularityBaseline(const RelationTensor& tensor);
// Per-(action, role) majority: the mean known score of the column.
Scorer MajorityBaseline(const RelationTensor& tensor);
// k nearest objects by cosine similarity of their feature vectors, averaging
// their known scores of the column (majority where none is known).
Scorer KnnBaseline(const RelationTensor& tensor, int k);

// The validation metric used to compare fits: AUC when `valid` holds both
// labels, filtered link-prediction MRR on its positive cells otherwise.
struct ValidMetric {
  std::string name;  // "auc" or "mrr"
  double value = 0.0;
};
ValidMetric ScoreValidation(const Scorer& scorer, const Vocabulary& vocabulary,
                            std::span<const CellKey> valid, std::span<const double> labels,
                            const std::unordered_set<uint64_t>& filter);

// Picks the learner parameters on `valid` (or by k-fold cross-validation on
// the tensor's cells when `valid` is empty; folds group whole objects when
// `group_by_object`), then refits on the whole tensor — or on `final_tensor`
// when given (e.g. train + valid: the validation labels, once they have
// chosen the parameters, are training data like any other).
struct Selection {
  Params params;
  ValidMetric metric;
  std::vector<std::pair<Params, double>> tried;
  std::unique_ptr<Model> model;
};
absl::StatusOr<Selection> SelectAndFit(const Learner& learner, const RelationTensor& tensor,
                                       std::span<const NamedCell> valid, const FitOptions& options,
                                       bool group_by_object = false, int folds = 3,
                                       const RelationTensor* final_tensor = nullptr);

// The tensor with the cells of `more` added (entities they name are added
// too; a cell already known is merged as RelationTensor::Add does).
absl::StatusOr<RelationTensor> WithCells(const RelationTensor& tensor,
                                         std::span<const NamedCell> more);

// Withholds a random `fraction` of the known cells, fits on the rest and
// judges the fit on the held-out cells (the withheld ones and a weighted
// sample of unobserved ones, HeldOutCells): its ranking (AUC) and its
// calibrated probabilities (log-loss, Brier, ECE), next to the same figures
// of the per-column base rate of the cells it was fitted on. The server's
// promotion gate decides on these.
struct ValidationReport {
  ValidMetric metric;
  double auc = 0.0;       // the fit's decisions, held-out cells holding against not
  double base_auc = 0.0;  // the base rate's on the same cells
  CalibrationReport calibration, base_calibration;
  size_t withheld = 0;    // known cells withheld
  size_t positives = 0, known_negatives = 0, unobserved_sampled = 0;
};
absl::StatusOr<ValidationReport> Validate(const Learner& learner, const RelationTensor& tensor,
                                          const FitOptions& options, double fraction = 0.1);

}  // namespace roar::learners
