// Private helpers shared by the learners: checking a tensor is learnable,
// parameter parsing, calibration of decision values, byte (de)serialisation,
// parallel loops and progress reporting.
#pragma once

#include <cstdint>
#include <cstring>
#include <functional>
#include <initializer_list>
#include <span>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "roar/learners/learner.h"
#include "roar/learners/tensor.h"

namespace roar::learners::internal {

// INVALID_ARGUMENT when the tensor has nothing to learn from: no cells, fewer
// than two objects, no cell that holds, or all-equal scores with no
// unobserved cell left to rank.
absl::Status CheckTrainable(const RelationTensor& tensor);

// Reads typed parameters, remembering which ones were used; Finish() reports
// unknown names and the first parse error.
class ParamReader {
 public:
  explicit ParamReader(const Params& params) : params_(params) {}
  double Double(const std::string& name, double fallback, double low, double high);
  int Int(const std::string& name, int fallback, int low, int high);
  std::string Choice(const std::string& name, const std::string& fallback,
                     const std::vector<std::string>& choices);
  // The parameters as used, defaults filled in.
  const Params& used() const { return used_; }
  absl::Status Finish() const;

 private:
  const Params& params_;
  Params used_;
  absl::Status error_;
};

// Fits score = sigmoid(scale * decision + offset) to labelled decisions by
// weighted logistic regression; returns {scale, offset}.
std::pair<double, double> FitCalibration(std::span<const double> decisions,
                                         std::span<const double> labels,
                                         std::span<const double> weights);

// Fits the model's score mapping (decision → calibrated probability) on
// labelled cells the same learner did not see: `how` = "holdout" refits it
// without a withheld tenth of the cells (five folds covering every cell below
// 200 cells) and maps its decisions on those cells and on a weighted sample
// of unobserved ones (HeldOutCells); "train" maps the model's own decisions
// on its training cells (cheaper; unseen cells then score lower). Platt's
// smoothed targets keep probabilities from few cells modest.
absl::Status Calibrate(const Learner& learner, const RelationTensor& tensor,
                       const FitOptions& options, const std::string& how, Model& model);

// The logit of a decision's place among the calibration cells (the model's
// knots, interpolated linearly; the decision itself without knots).
double KnotLogit(const Model::Common& common, double decision);

// A copy of `tensor` with the same dictionaries and features and only the
// cells for which keep(i) is true.
RelationTensor Subset(const RelationTensor& tensor, const std::function<bool(size_t)>& keep);

// Fills the vocabulary and sorted known keys of a model's common part.
Model::Common MakeCommon(const RelationTensor& tensor);

// Whether the tensor has lexical features ("lex:...") / other features.
bool HasLexicalFeatures(const RelationTensor& tensor);
bool HasOtherFeatures(const RelationTensor& tensor);

// Every parameter set of `grid` once with each of `values` for `name`.
std::vector<Params> CrossWith(const std::vector<Params>& grid, const std::string& name,
                              std::initializer_list<const char*> values);

// Runs fn(begin, end) over [0, n) split into `threads` contiguous chunks.
void ParallelFor(int threads, size_t n, const std::function<void(size_t, size_t, int)>& fn);

// CANCELLED if a stop was requested.
inline absl::Status CheckStop(const std::stop_token& stop) {
  return stop.stop_requested() ? absl::CancelledError("fit stopped by its stop token")
                               : absl::OkStatus();
}

// Reports progress if the callback is set.
inline void Report(const FitOptions& options, double fraction, std::string_view message) {
  if (options.progress) options.progress(fraction, message);
}

// Appends plain values to a byte string.
class ByteWriter {
 public:
  explicit ByteWriter(std::string* out) : out_(out) {}
  template <typename T>
  void Pod(const T& v) {
    out_->append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void Str(std::string_view s) {
    Pod<uint64_t>(s.size());
    out_->append(s.data(), s.size());
  }
  void Doubles(std::span<const double> v) {
    Pod<uint64_t>(v.size());
    out_->append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
  }

 private:
  std::string* out_;
};

// Reads what ByteWriter wrote; every read checks bounds and sets ok() false.
class ByteReader {
 public:
  explicit ByteReader(std::string_view in) : in_(in) {}
  template <typename T>
  T Pod() {
    T v{};
    if (!Need(sizeof(T))) return v;
    std::memcpy(&v, in_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string Str() {
    const auto n = Pod<uint64_t>();
    if (!Need(n)) return {};
    std::string s(in_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  std::vector<double> Doubles() {
    const auto n = Pod<uint64_t>();
    if (n > in_.size() / sizeof(double) || !Need(n * sizeof(double))) {
      ok_ = false;
      return {};
    }
    std::vector<double> v(n);
    std::memcpy(v.data(), in_.data() + pos_, n * sizeof(double));
    pos_ += n * sizeof(double);
    return v;
  }
  bool ok() const { return ok_; }
  bool done() const { return pos_ == in_.size(); }

 private:
  bool Need(size_t n) {
    if (!ok_ || in_.size() - pos_ < n) ok_ = false;
    return ok_;
  }
  std::string_view in_;
  size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace roar::learners::internal
