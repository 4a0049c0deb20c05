// The learner interface (fit with a stop token, progress and a status result),
// the trained model that scores cells with a confidence, and the registry of
// learners by name.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "roar/learners/tensor.h"

namespace roar::learners {

// Reports progress: a fraction in [0, 1] and a short message.
using ProgressFn = std::function<void(double fraction, std::string_view message)>;

// Learner parameters by name (e.g. {"rank", "32"}); unknown names are an
// INVALID_ARGUMENT, absent ones take the learner's defaults.
using Params = std::map<std::string, std::string>;

// How a fit runs.
struct FitOptions {
  // Stops the fit early; Fit then returns CANCELLED.
  std::stop_token stop;
  // Called now and then from the fitting thread (may be empty).
  ProgressFn progress;
  // Worker threads (>= 1).
  int threads = 1;
  // Learner parameters.
  Params params;
  // Seed of every random choice, so that a fit is reproducible.
  uint64_t seed = 1;
};

// A predicted cell value: score = the calibrated probability that the cell
// holds, and confidence in [0, 1] on the scale of facts (README "Confidence"):
// how far the probability is from a coin toss, |2p − 1|, bounded by the
// evidence the model had about the cell's object and column, 1 − 2^(−W) for
// the smaller of their total known weights.
struct Prediction {
  double score = 0.0;
  double confidence = 0.0;
};

// A cell with its prediction, named.
struct ScoredCell {
  std::string object, action, role;
  Prediction prediction;
};

// The entity names a model knows, in the ids it uses.
struct Vocabulary {
  TensorKind kind = TensorKind::kAffordance;
  std::vector<std::string> objects, actions, roles;
};

// A trained model. Thread-safe for concurrent const use.
class Model {
 public:
  virtual ~Model() = default;

  // The name of the learner that made it ("ha", "mmr").
  virtual std::string learner() const = 0;
  // The parameters it was fitted with (defaults filled in).
  virtual Params params() const = 0;
  // The names behind the ids.
  virtual const Vocabulary& vocabulary() const = 0;

  // Raw decision values for cells by id (larger = more likely to hold);
  // ids outside the vocabulary are a programmer error.
  virtual void Decide(std::span<const CellKey> cells, std::span<double> out) const = 0;
  // Score and confidence for cells by id.
  void Predict(std::span<const CellKey> cells, std::span<Prediction> out) const;
  // Score and confidence for one cell by name; NOT_FOUND names an unknown entity.
  absl::StatusOr<Prediction> Predict(std::string_view object, std::string_view action,
                                     std::string_view role) const;
  // Whether the cell was known (a training cell) when the model was fitted.
  bool IsKnown(const CellKey& key) const;
  // The cells of `object` that were not known, predicted to hold (score >=
  // 0.5) with confidence >= `min_confidence`, best first, at most `limit`.
  absl::StatusOr<std::vector<ScoredCell>> TopMissing(std::string_view object, size_t limit,
                                                     double min_confidence) const;

  // The model as bytes (a versioned binary format), and back via LoadModel.
  std::string Serialize() const;
  // Writes Serialize() to `path`.
  absl::Status Save(const std::string& path) const;

  // Maps a cell's decision value to score and confidence (the mapping is
  // fitted on held-out cells; decisions beyond the range it was fitted on are
  // held at its ends, so that no probability is extrapolated).
  Prediction Calibrate(const CellKey& key, double decision) const;
  // The evidence bound of a cell's confidence: 1 − 2^(−min(W_object, W_column)).
  double EvidenceBound(const CellKey& key) const;

 protected:
  Model() = default;
  // Learner-specific payload of Serialize().
  virtual void SerializePayload(std::string* out) const = 0;

 public:
  // Shared state set by the learners (not for users).
  struct Common {
    Vocabulary vocabulary;
    std::vector<uint64_t> known;  // sorted PackKey of training cells
    double calib_scale = 1.0, calib_offset = 0.0;
    // The decision range the mapping was fitted on.
    double calib_low = -1e300, calib_high = 1e300;
    // The decision's place among the calibration cells, as knots (decision,
    // logit of the weighted share of cells at or below it) interpolated
    // linearly; the logistic maps that logit (empty: the raw decision).
    std::vector<double> knot_decisions, knot_logits;
    // Total known weight per object id, and per column (action * roles + role).
    std::vector<double> object_evidence, column_evidence;
  };
  Common& common() { return common_; }
  const Common& common() const { return common_; }

 private:
  Common common_;
};

// A learner: fits a model to a tensor.
class Learner {
 public:
  virtual ~Learner() = default;
  // Its registered name.
  virtual std::string name() const = 0;
  // Parameter names it takes, with a one-line description and the default.
  virtual std::vector<std::pair<std::string, std::string>> ParamHelp() const = 0;
  // OK if Fit accepts `params` (by the same rule); otherwise INVALID_ARGUMENT
  // naming the first bad parameter and what it may be (a range or the
  // choices), or the unknown name and the known ones. What depends on the
  // data (e.g. solver=dual's size limit) is Fit's to check.
  virtual absl::Status CheckParams(const Params& params) const = 0;
  // Candidate parameter sets for selection on validation data.
  virtual std::vector<Params> ParamGrid(const RelationTensor& tensor) const = 0;
  // Fits a model. INVALID_ARGUMENT for data it cannot learn from (no cells,
  // a single object, all-equal scores with no unobserved cell, bad
  // parameters); CANCELLED when `options.stop` was requested.
  virtual absl::StatusOr<std::unique_ptr<Model>> Fit(const RelationTensor& tensor,
                                                     const FitOptions& options) const = 0;
  // Rebuilds a model from its Serialize() payload.
  virtual absl::StatusOr<std::unique_ptr<Model>> Load(std::string_view payload,
                                                      Model::Common common) const = 0;
};

// Makes learners of one name.
using LearnerFactory = std::function<std::unique_ptr<Learner>()>;

// Registers a learner by name at static-initialisation time (common::Registry: a name
// registered twice aborts at start); returns true.
bool RegisterLearner(const std::string& name, LearnerFactory factory);
// The learner registered as `name`; NOT_FOUND lists the known names.
absl::StatusOr<std::unique_ptr<Learner>> MakeLearner(std::string_view name);
// The registered names, sorted.
std::vector<std::string> LearnerNames();

// Reads a model from Serialize() bytes; INVALID_ARGUMENT if they are not one.
absl::StatusOr<std::unique_ptr<Model>> LoadModel(std::string_view bytes);
// Reads a model from a file written by Model::Save.
absl::StatusOr<std::unique_ptr<Model>> LoadModelFile(const std::string& path);

}  // namespace roar::learners
