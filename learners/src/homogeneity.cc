// Homogeneity analysis ("ha", Gifi; multiple correspondence analysis): every
// column (action, role) of the unfolded tensor — and in a graph also every
// (head, relation) column of the transposed unfolding — is a categorical
// variable with a `present` and an `absent` category (fuzzy-coded by score;
// unobserved cells of observed rows are `absent` with a lower weight);
// object features add high/low variables. The object scores are the leading
// singular vectors of the normalised indicator matrix, computed with Spectra
// on an implicit operator whose sparse part is a CHOLMOD matrix (the dense
// closed-world `absent` block is a rank-one term, never stored). A cell is
// scored by how much nearer its object point lies to the variable's
// `present` point than to its `absent` point.
#include <Spectra/SymEigsSolver.h>

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_set>

#include "absl/strings/str_cat.h"
#include "cholmod.h"
#include "fit_support.h"
#include "roar/common/status.h"
#include "roar/learners/learner.h"
#include "roar/learners/lexicon.h"

namespace roar::learners {
namespace {

using internal::ByteReader;
using internal::ByteWriter;

// Column layout shared by fit and model: out-columns a·n_r + r, then (graph)
// in-columns n_a·n_r + h·n_a + a.
struct Layout {
  int64_t na = 0, nr = 0, no = 0;
  bool graph = false;
  int64_t Out(const CellKey& k) const { return k.action * nr + k.role; }
  int64_t In(const CellKey& k) const { return na * nr + k.object * na + k.action; }
  int64_t size() const { return na * nr + (graph ? no * na : 0); }
};

class HomogeneityModel final : public Model {
 public:
  HomogeneityModel(Common common, Params params, Eigen::MatrixXd points,
                   std::vector<int32_t> active, Eigen::MatrixXd delta, Eigen::VectorXd offset,
                   double floor)
      : params_(std::move(params)),
        points_(std::move(points)),
        active_(std::move(active)),
        delta_(std::move(delta)),
        offset_(std::move(offset)),
        floor_(floor) {
    this->common() = std::move(common);
    const Vocabulary& v = vocabulary();
    layout_.na = static_cast<int64_t>(v.actions.size());
    layout_.nr = static_cast<int64_t>(v.roles.size());
    layout_.no = static_cast<int64_t>(v.objects.size());
    layout_.graph = v.kind == TensorKind::kGraph;
  }

  std::string learner() const override { return "ha"; }
  Params params() const override { return params_; }
  const Vocabulary& vocabulary() const override { return common().vocabulary; }

  void Decide(std::span<const CellKey> cells, std::span<double> out) const override {
    for (size_t i = 0; i < cells.size(); ++i) {
      const CellKey& k = cells[i];
      double d = Side(k.object, layout_.Out(k));
      if (layout_.graph) d = 0.5 * (d + Side(k.role, layout_.In(k)));
      out[i] = d;
    }
  }

 protected:
  void SerializePayload(std::string* out) const override {
    ByteWriter w(out);
    w.Pod<int64_t>(points_.rows());
    w.Pod<int64_t>(points_.cols());
    w.Doubles(std::span<const double>(points_.data(), static_cast<size_t>(points_.size())));
    w.Pod<uint64_t>(active_.size());
    for (int32_t a : active_) w.Pod(a);
    w.Pod<int64_t>(delta_.cols());
    w.Doubles(std::span<const double>(delta_.data(), static_cast<size_t>(delta_.size())));
    w.Doubles(std::span<const double>(offset_.data(), static_cast<size_t>(offset_.size())));
    w.Pod(floor_);
  }

 private:
  // The decision for row `row` in column `column`: ‖x − absent‖² − ‖x − present‖².
  double Side(int32_t row, int64_t column) const {
    const int32_t j = active_[static_cast<size_t>(column)];
    if (j < 0) return floor_;
    return points_.row(row).dot(delta_.col(j)) + offset_(j);
  }

  Params params_;
  Layout layout_;
  Eigen::MatrixXd points_;       // object points, n × k
  std::vector<int32_t> active_;  // column -> variable, -1 if it has no present cell
  Eigen::MatrixXd delta_;        // 2 (present − absent) per variable, k × J
  Eigen::VectorXd offset_;       // ‖absent‖² − ‖present‖² per variable
  double floor_;
};

// RAII wrapper of a CHOLMOD workspace.
class Cholmod {
 public:
  Cholmod() { cholmod_start(&common_); }
  ~Cholmod() { cholmod_finish(&common_); }
  Cholmod(const Cholmod&) = delete;
  Cholmod& operator=(const Cholmod&) = delete;
  cholmod_common* get() { return &common_; }

 private:
  cholmod_common common_;
};

// The normalised indicator matrix S = D_r^{-1/2} (G − r cᵀ/N) D_c^{-1/2}
// with G = E + w·m·aᵀ (E sparse, m the observed rows, a the absent columns).
class IndicatorOperator {
 public:
  IndicatorOperator(cholmod_sparse* e, Eigen::VectorXd m, Eigen::VectorXd a, double w, int threads)
      : e_(e), m_(std::move(m)), a_(std::move(a)), w_(w), threads_(std::max(threads, 1)) {
    const auto n = static_cast<Eigen::Index>(e->nrow), p = static_cast<Eigen::Index>(e->ncol);
    Eigen::VectorXd ones_p = Eigen::VectorXd::Ones(p), ones_n = Eigen::VectorXd::Ones(n);
    r_ = Apply(ones_p);
    c_ = ApplyT(ones_n);
    total_ = r_.sum();
    rs_ = r_.unaryExpr([](double v) { return v > 1e-12 ? 1.0 / std::sqrt(v) : 0.0; });
    cs_ = c_.unaryExpr([](double v) { return v > 1e-12 ? 1.0 / std::sqrt(v) : 0.0; });
  }
  // G x and Gᵀ y.
  Eigen::VectorXd Apply(const Eigen::VectorXd& x) {
    Eigen::VectorXd y = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(e_->nrow));
    Mult(0, x, &y);
    y += (w_ * a_.dot(x)) * m_;
    return y;
  }
  Eigen::VectorXd ApplyT(const Eigen::VectorXd& y) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(e_->ncol));
    Mult(1, y, &x);
    x += (w_ * m_.dot(y)) * a_;
    return x;
  }
  // Gᵀ Y for a block Y (n × b), every column in one pass.
  Eigen::MatrixXd ApplyTBlock(const Eigen::MatrixXd& y) {
    Eigen::MatrixXd x = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(e_->ncol), y.cols());
    Product(true, y.data(), x.data(), y.cols());
    x += a_ * ((w_ * m_.transpose()) * y);
    return x;
  }
  // S x and Sᵀ y.
  Eigen::VectorXd S(const Eigen::VectorXd& x) {
    const Eigen::VectorXd u = cs_.cwiseProduct(x);
    return rs_.cwiseProduct(Apply(u) - r_ * (c_.dot(u) / total_));
  }
  Eigen::VectorXd ST(const Eigen::VectorXd& y) {
    const Eigen::VectorXd t = rs_.cwiseProduct(y);
    return cs_.cwiseProduct(ApplyT(t) - c_ * (r_.dot(t) / total_));
  }
  const Eigen::VectorXd& row_sums() const { return r_; }
  const Eigen::VectorXd& col_sums() const { return c_; }
  const Eigen::VectorXd& row_scale() const { return rs_; }
  double total() const { return total_; }

 private:
  void Mult(int transpose, const Eigen::VectorXd& in, Eigen::VectorXd* out) {
    Product(transpose != 0, in.data(), out->data(), 1);
  }

  // out += E in (or Eᵀ in) for `cols` column-major vectors, straight on the
  // CHOLMOD arrays. Large block products are split by ranges of E's columns
  // with about the same number of entries: Eᵀ writes disjoint outputs, E
  // sums one partial output per thread.
  void Product(bool transpose, const double* in, double* out, Eigen::Index cols) const {
    const auto* ep = static_cast<const int*>(e_->p);
    const auto* ei = static_cast<const int*>(e_->i);
    const auto* ex = static_cast<const double*>(e_->x);
    const auto n = static_cast<Eigen::Index>(e_->nrow), p = static_cast<Eigen::Index>(e_->ncol);
    const Eigen::Index in_rows = transpose ? n : p, out_rows = transpose ? p : n;
    auto run = [&](Eigen::Index j0, Eigen::Index j1, double* target) {
      for (Eigen::Index c = 0; c < cols; ++c) {
        const double* x = in + c * in_rows;
        double* y = target + c * out_rows;
        for (Eigen::Index j = j0; j < j1; ++j) {
          if (transpose) {
            double sum = 0;
            for (int k = ep[j]; k < ep[j + 1]; ++k) sum += ex[k] * x[ei[k]];
            y[j] += sum;
          } else {
            const double xj = x[j];
            if (xj == 0) continue;
            for (int k = ep[j]; k < ep[j + 1]; ++k) y[ei[k]] += ex[k] * xj;
          }
        }
      }
    };
    const int64_t nnz = ep[p];
    const int threads = cols > 1 && nnz * cols >= kParallelEntries ? threads_ : 1;
    if (threads <= 1) {
      run(0, p, out);
      return;
    }
    // Column ranges with equal shares of the entries.
    std::vector<Eigen::Index> bound(static_cast<size_t>(threads) + 1, p);
    bound[0] = 0;
    for (int t = 1; t < threads; ++t) {
      const int64_t want = nnz * t / threads;
      bound[static_cast<size_t>(t)] = std::lower_bound(ep, ep + p + 1, want) - ep;
    }
    std::vector<Eigen::VectorXd> partial(transpose ? 0 : static_cast<size_t>(threads - 1));
    internal::ParallelFor(threads, static_cast<size_t>(threads), [&](size_t lo, size_t hi, int) {
      for (size_t t = lo; t < hi; ++t) {
        double* target = out;
        if (!transpose && t > 0) {
          partial[t - 1] = Eigen::VectorXd::Zero(out_rows * cols);
          target = partial[t - 1].data();
        }
        run(bound[t], bound[t + 1], target);
      }
    });
    for (const auto& part : partial) {
      Eigen::Map<Eigen::VectorXd>(out, out_rows * cols) += part;
    }
  }

  // Only block products this large run on several threads: the single
  // vectors of the eigen solver are short, latency-bound calls, and
  // splitting them loses more to starting and waiting for threads (the more
  // so when other work shares the cores) than it saves.
  static constexpr int64_t kParallelEntries = 1 << 20;

  cholmod_sparse* e_;
  Eigen::VectorXd m_, a_;
  double w_;
  int threads_;
  Eigen::VectorXd r_, c_, rs_, cs_;
  double total_ = 0;
};

// SᵀS (or SSᵀ when that is smaller) for Spectra.
class GramOp {
 public:
  using Scalar = double;
  GramOp(IndicatorOperator& s, bool rows, Eigen::Index size, const std::stop_token& stop)
      : s_(s), rows_(rows), size_(size), stop_(stop) {}
  Eigen::Index rows() const { return size_; }
  Eigen::Index cols() const { return size_; }
  void perform_op(const double* x_in, double* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, size_);
    Eigen::Map<Eigen::VectorXd> y(y_out, size_);
    if (stop_.stop_requested()) {  // the solver gives up; Fit reports CANCELLED
      y.setZero();
      return;
    }
    y = rows_ ? s_.S(s_.ST(x)) : s_.ST(s_.S(x));
  }

 private:
  IndicatorOperator& s_;
  bool rows_;
  Eigen::Index size_;
  std::stop_token stop_;
};

// What a fit's parameters say, read by the one rule that Fit and CheckParams
// share.
struct HaSettings {
  int dims = 16;
  double absent_weight = 0.2, feature_weight = 1.0, principal = 1.0, neighbour_weight = 3.0;
  double lexicon_weight = 1.0;
  std::string calibration, solver;
  Params used;  // the parameters as used, defaults filled in
};

absl::StatusOr<HaSettings> ReadSettings(const Params& params) {
  internal::ParamReader pr(params);
  HaSettings s;
  s.dims = pr.Int("dims", 16, 1, 1000);
  s.absent_weight = pr.Double("absent_weight", 0.2, 0.0, 1.0);
  s.feature_weight = pr.Double("feature_weight", 1.0, 0.0, 1e6);
  s.lexicon_weight = pr.Double("lexicon_weight", 1.0, 0.0, 1e6);
  s.principal = pr.Double("principal", 1.0, 0.0, 4.0);
  s.neighbour_weight = pr.Double("neighbour_weight", 3.0, 0.0, 1e6);
  s.calibration = pr.Choice("calibration", "holdout", {"holdout", "train"});
  s.solver = pr.Choice("solver", "sparse", {"sparse", "dense"});
  ROAR_RETURN_IF_ERROR(pr.Finish());
  s.used = pr.used();
  return s;
}

class HomogeneityLearner final : public Learner {
 public:
  std::string name() const override { return "ha"; }

  std::vector<std::pair<std::string, std::string>> ParamHelp() const override {
    return {{"calibration",
             "holdout (score mapping fitted on withheld cells) or train; default holdout"},
            {"solver",
             "sparse (Spectra on the implicit operator) or dense (Eigen SVD, a baseline); default "
             "sparse"},
            {"dims", "number of dimensions of the object space; default 16"},
            {"absent_weight", "weight of unobserved cells (closed world); default 0.2"},
            {"feature_weight", "weight of each object-feature variable; default 1"},
            {"lexicon_weight",
             "weight of each lexical variable (lex:..., held by the object or not); default 1"},
            {"principal", "dimension scaling σ^p: 1 principal coordinates, 0 standard; default 1"},
            {"neighbour_weight", "graphs: weight of the related-to-entity variables; default 3"}};
  }

  absl::Status CheckParams(const Params& params) const override {
    return ReadSettings(params).status();
  }

  std::vector<Params> ParamGrid(const RelationTensor& tensor) const override {
    // With lexical features, each shape also with the lexical variables off
    // and at two weights: the data decide whether the lexicon helps.
    if (internal::HasLexicalFeatures(tensor)) {
      if (tensor.kind() == TensorKind::kGraph) {
        return internal::CrossWith(ShapeGrid(tensor), "lexicon_weight", {"0", "1"});
      }
      return internal::CrossWith(ShapeGrid(tensor), "lexicon_weight", {"0", "1", "3"});
    }
    return ShapeGrid(tensor);
  }

  static std::vector<Params> ShapeGrid(const RelationTensor& tensor) {
    std::vector<Params> grid;
    const bool features = internal::HasOtherFeatures(tensor);
    if (tensor.kind() == TensorKind::kGraph) {
      for (const char* dims : {"32", "64", "100"}) {
        for (const char* nb : {"3", "5"}) {
          grid.push_back(
              Params{{"dims", dims}, {"neighbour_weight", nb}, {"absent_weight", "0.1"}});
        }
      }
      return grid;
    }
    for (const char* dims : {"8", "16", "32", "64"}) {
      for (const char* w : {"0.1", "0.5"}) {
        Params p{{"dims", dims}, {"absent_weight", w}};
        if (features) p.emplace("feature_weight", "3");
        grid.push_back(std::move(p));
      }
    }
    return grid;
  }

  absl::StatusOr<std::unique_ptr<Model>> Fit(const RelationTensor& tensor,
                                             const FitOptions& options) const override {
    ROAR_RETURN_IF_ERROR(internal::CheckTrainable(tensor));
    ROAR_ASSIGN_OR_RETURN(const HaSettings settings, ReadSettings(options.params));
    const int dims = settings.dims;
    const double w = settings.absent_weight;
    const double feature_weight = settings.feature_weight;
    const double lexicon_weight = settings.lexicon_weight;
    const double principal = settings.principal;
    const double neighbour_weight = settings.neighbour_weight;
    const std::string& calibration = settings.calibration;
    const std::string& solver = settings.solver;
    internal::Report(options, 0.0, "coding variables");

    Layout layout;
    layout.na = tensor.actions().size();
    layout.nr = tensor.roles().size();
    layout.no = tensor.objects().size();
    layout.graph = tensor.kind() == TensorKind::kGraph;
    const int64_t n = layout.no;
    // Variables: columns with at least one cell that holds.
    // Graphs may add one variable per entity: "related to it" (either way).
    const bool neighbours = layout.graph && neighbour_weight > 0;
    std::vector<int32_t> active(static_cast<size_t>(layout.size() + (neighbours ? n : 0)), -1);
    int32_t nvars = 0;
    auto activate = [&](int64_t col) {
      if (active[static_cast<size_t>(col)] < 0) active[static_cast<size_t>(col)] = nvars++;
    };
    for (const Cell& c : tensor.cells()) {
      if (c.score < 0.5) continue;
      activate(layout.Out(c.key));
      if (layout.graph) activate(layout.In(c.key));
      if (neighbours) {
        activate(layout.size() + c.key.object);
        activate(layout.size() + c.key.role);
      }
    }
    // Feature variables: above / not above the feature's median; a lexical
    // feature (a hypernym, part or lexicographer file) is held or not.
    const int32_t nf = feature_weight > 0 || lexicon_weight > 0 ? tensor.features().size() : 0;
    std::vector<bool> lexical(static_cast<size_t>(nf), false);
    for (int32_t f = 0; f < nf; ++f) {
      lexical[static_cast<size_t>(f)] = IsLexicalFeature(tensor.features().Name(f));
    }
    std::vector<std::vector<double>> values(static_cast<size_t>(nf));
    for (int32_t o = 0; o < n; ++o) {
      for (auto [f, v] : tensor.FeaturesOf(o)) {
        if (f < nf) values[static_cast<size_t>(f)].push_back(v);
      }
    }
    std::vector<double> median(static_cast<size_t>(nf), 0.0);
    for (int32_t f = 0; f < nf; ++f) {
      auto& v = values[static_cast<size_t>(f)];
      if (v.empty()) continue;
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      median[static_cast<size_t>(f)] = v[v.size() / 2];
    }
    const int64_t p = 2 * static_cast<int64_t>(nvars) + 2 * nf;

    Eigen::VectorXd m = Eigen::VectorXd::Zero(n), a = Eigen::VectorXd::Zero(p);
    for (const Cell& c : tensor.cells()) m(c.key.object) = 1.0;
    if (layout.graph) {
      for (const Cell& c : tensor.cells()) m(c.key.role) = 1.0;
    }
    for (int32_t j = 0; j < nvars; ++j) a(2 * j + 1) = 1.0;
    // Sparse part E: fuzzy-coded known cells (minus the implicit absent
    // weight they replace) and feature categories.
    struct Entry {
      int32_t row = 0, col = 0;
      double value = 0.0;
    };
    std::vector<Entry> entries;
    entries.reserve(tensor.cells().size() * (layout.graph ? 4 : 2));
    auto code = [&](int64_t row, int64_t col, const Cell& c, double scale) {
      const int32_t j = active[static_cast<size_t>(col)];
      if (j < 0) return;
      // Zeros are not stored (a known negative has none in `present`).
      const double present = scale * c.weight * c.score;
      const double absent = scale * c.weight * (1.0 - c.score) - w;
      if (present != 0) entries.push_back({static_cast<int32_t>(row), 2 * j, present});
      if (absent != 0) entries.push_back({static_cast<int32_t>(row), 2 * j + 1, absent});
    };
    for (const Cell& c : tensor.cells()) {
      code(c.key.object, layout.Out(c.key), c, 1.0);
      if (layout.graph) code(c.key.role, layout.In(c.key), c, 1.0);
    }
    if (neighbours) {
      // One entry per related pair, however many relations link them.
      std::unordered_set<uint64_t> seen;
      for (const Cell& c : tensor.cells()) {
        if (c.score < 0.5) continue;
        for (auto [row, other] :
             {std::pair(c.key.object, c.key.role), std::pair(c.key.role, c.key.object)}) {
          if (!seen.insert(PackKey({row, 0, other})).second) continue;
          const int32_t j = active[static_cast<size_t>(layout.size() + other)];
          entries.push_back({row, 2 * j, neighbour_weight});
          entries.push_back({row, 2 * j + 1, -w});
        }
      }
    }
    for (int32_t o = 0; o < n; ++o) {
      for (auto [f, v] : tensor.FeaturesOf(o)) {
        if (f >= nf) continue;
        if (lexical[static_cast<size_t>(f)]) {
          if (lexicon_weight > 0) {
            entries.push_back({o, static_cast<int32_t>(2 * nvars + 2 * f), lexicon_weight * v});
          }
          continue;
        }
        if (feature_weight <= 0) continue;
        const int64_t col = 2 * nvars + 2 * f + (v > median[static_cast<size_t>(f)] ? 0 : 1);
        entries.push_back({o, static_cast<int32_t>(col), feature_weight});
      }
    }
    Cholmod cm;
    // Compressed columns straight from the entries by a counting sort (each
    // (row, column) occurs once; CHOLMOD's products do not need sorted rows).
    cholmod_sparse* e =
        cholmod_allocate_sparse(static_cast<size_t>(n), static_cast<size_t>(p), entries.size(),
                                /*sorted=*/0, /*packed=*/1, /*stype=*/0, CHOLMOD_REAL, cm.get());
    if (e != nullptr) {
      auto* ep = static_cast<int*>(e->p);
      auto* ei = static_cast<int*>(e->i);
      auto* ex = static_cast<double*>(e->x);
      std::fill(ep, ep + p + 1, 0);
      for (const Entry& en : entries) ++ep[en.col + 1];
      for (int64_t j = 0; j < p; ++j) ep[j + 1] += ep[j];
      std::vector<int> next(ep, ep + p);
      for (const Entry& en : entries) {
        const int k = next[static_cast<size_t>(en.col)]++;
        ei[k] = en.row;
        ex[k] = en.value;
      }
    }
    std::vector<Entry>().swap(entries);
    if (e == nullptr) return absl::ResourceExhaustedError("cannot build the indicator matrix");
    struct Free {
      Cholmod& cm;
      cholmod_sparse* e;
      ~Free() { cholmod_free_sparse(&e, cm.get()); }
    } free_e{cm, e};
    ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));

    IndicatorOperator s(e, m, a, w, options.threads);
    const bool by_rows = n <= p;
    const Eigen::Index size = by_rows ? n : p;
    const Eigen::Index k = std::max<Eigen::Index>(1, std::min<Eigen::Index>(dims, size - 2));
    internal::Report(options, 0.1, absl::StrCat("truncated SVD, ", k, " dimensions"));
    Eigen::VectorXd sigma;
    Eigen::MatrixXd u;  // n × k left singular vectors
    if (solver == "dense") {
      // Baseline: the whole normalised indicator matrix, dense, and Eigen's
      // divide-and-conquer SVD (what the sparse solve avoids).
      Eigen::MatrixXd dense(n, p);
      Eigen::VectorXd unit = Eigen::VectorXd::Zero(p);
      for (Eigen::Index j = 0; j < p; ++j) {
        unit(j) = 1;
        dense.col(j) = s.S(unit);
        unit(j) = 0;
        if (j % 256 == 0) ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));
      }
      Eigen::BDCSVD<Eigen::MatrixXd> svd(dense, Eigen::ComputeThinU);
      sigma = svd.singularValues().head(k);
      u = svd.matrixU().leftCols(k);
    } else if (size <= 400) {
      // Small problems: the Gram matrix itself, column by column.
      Eigen::MatrixXd gram(size, size);
      GramOp op(s, by_rows, size, options.stop);
      Eigen::VectorXd unit = Eigen::VectorXd::Zero(size);
      for (Eigen::Index i = 0; i < size; ++i) {
        unit(i) = 1;
        op.perform_op(unit.data(), gram.col(i).data());
        unit(i) = 0;
      }
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (gram + gram.transpose()));
      Eigen::MatrixXd vecs(size, k);
      sigma.resize(k);
      for (Eigen::Index i = 0; i < k; ++i) {
        sigma(i) = std::sqrt(std::max(eig.eigenvalues()(size - 1 - i), 0.0));
        vecs.col(i) = eig.eigenvectors().col(size - 1 - i);
      }
      u = Left(s, by_rows, vecs, sigma, n);
    } else {
      GramOp op(s, by_rows, size, options.stop);
      const Eigen::Index ncv =
          std::min<Eigen::Index>(size, std::max<Eigen::Index>(2 * k + 1, k + 24));
      Spectra::SymEigsSolver<GramOp> eigs(op, k, ncv);
      eigs.init();
      eigs.compute(Spectra::SortRule::LargestAlge, 1000, 1e-6);
      ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));
      if (eigs.info() != Spectra::CompInfo::Successful) {
        return absl::InternalError("the truncated eigen solve did not converge");
      }
      sigma = eigs.eigenvalues().cwiseMax(0.0).cwiseSqrt();
      u = Left(s, by_rows, eigs.eigenvectors(), sigma, n);
    }
    ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));
    internal::Report(options, 0.8, "category points");
    // Object points (standard coordinates, optionally scaled by σ) and the
    // category points as weighted centroids of the objects in them.
    Eigen::MatrixXd x = s.row_scale().asDiagonal() * u * std::sqrt(s.total());
    x = x * sigma.array().pow(principal).matrix().asDiagonal();
    const Eigen::MatrixXd cat = s.ApplyTBlock(x);
    const Eigen::VectorXd& c = s.col_sums();
    Eigen::MatrixXd delta(x.cols(), nvars);
    Eigen::VectorXd offset(nvars);
    for (int32_t j = 0; j < nvars; ++j) {
      const Eigen::VectorXd pres = c(2 * j) > 0
                                       ? Eigen::VectorXd(cat.row(2 * j).transpose() / c(2 * j))
                                       : Eigen::VectorXd::Zero(x.cols());
      const Eigen::VectorXd abs =
          c(2 * j + 1) > 0 ? Eigen::VectorXd(cat.row(2 * j + 1).transpose() / c(2 * j + 1))
                           : Eigen::VectorXd::Zero(x.cols());
      delta.col(j) = 2.0 * (pres - abs);
      offset(j) = abs.squaredNorm() - pres.squaredNorm();
    }
    // Cells of columns that never hold rank below every other cell: below
    // the Cauchy–Schwarz bound of every decision.
    const double longest = x.rowwise().norm().maxCoeff();
    double floor = 0;
    for (int32_t j = 0; j < nvars; ++j) {
      floor = std::min(floor, offset(j) - longest * delta.col(j).norm());
    }
    floor -= 1.0;
    auto common = internal::MakeCommon(tensor);
    auto model = std::make_unique<HomogeneityModel>(std::move(common), settings.used, std::move(x),
                                                    std::move(active), std::move(delta),
                                                    std::move(offset), floor);
    ROAR_RETURN_IF_ERROR(internal::Calibrate(*this, tensor, options, calibration, *model));
    internal::Report(options, 1.0, "done");
    return model;
  }

  absl::StatusOr<std::unique_ptr<Model>> Load(std::string_view payload,
                                              Model::Common common) const override {
    ByteReader r(payload);
    const auto rows = r.Pod<int64_t>(), cols = r.Pod<int64_t>();
    std::vector<double> pts = r.Doubles();
    const auto nactive = r.Pod<uint64_t>();
    std::vector<int32_t> active;
    for (uint64_t i = 0; i < nactive && r.ok() && i <= payload.size(); ++i)
      active.push_back(r.Pod<int32_t>());
    const auto dcols = r.Pod<int64_t>();
    std::vector<double> delta = r.Doubles(), offset = r.Doubles();
    const auto floor = r.Pod<double>();
    if (!r.ok() || !r.done() || rows != static_cast<int64_t>(common.vocabulary.objects.size()) ||
        static_cast<int64_t>(pts.size()) != rows * cols ||
        static_cast<int64_t>(delta.size()) != cols * dcols ||
        static_cast<int64_t>(offset.size()) != dcols) {
      return absl::InvalidArgumentError("corrupt ha model payload");
    }
    for (int32_t j : active) {
      if (j >= dcols) return absl::InvalidArgumentError("corrupt ha model payload");
    }
    return std::make_unique<HomogeneityModel>(
        std::move(common), Params{}, Eigen::Map<Eigen::MatrixXd>(pts.data(), rows, cols),
        std::move(active), Eigen::Map<Eigen::MatrixXd>(delta.data(), cols, dcols),
        Eigen::Map<Eigen::VectorXd>(offset.data(), dcols), floor);
  }

 private:
  // Left singular vectors from the eigenvectors of SSᵀ (they are) or SᵀS (U = S V / σ).
  static Eigen::MatrixXd Left(IndicatorOperator& s, bool by_rows, const Eigen::MatrixXd& vecs,
                              const Eigen::VectorXd& sigma, Eigen::Index n) {
    if (by_rows) return vecs;
    Eigen::MatrixXd u(n, vecs.cols());
    for (Eigen::Index i = 0; i < vecs.cols(); ++i) {
      u.col(i) = sigma(i) > 1e-12 ? Eigen::VectorXd(s.S(vecs.col(i)) / sigma(i))
                                  : Eigen::VectorXd::Zero(n);
    }
    return u;
  }
};

const bool kRegistered =
    RegisterLearner("ha", [] { return std::make_unique<HomogeneityLearner>(); });

}  // namespace
}  // namespace roar::learners
