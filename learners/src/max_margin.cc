// The tensor max-margin relation learner ("mmr"): maximum margin regression
// on tensor-product features. The joint kernel is the Hadamard product of the
// object, action and role profile kernels; each is replaced by a low-rank
// feature map so that the primal operator W (d_o × d_a·d_r) stays small and
// every pass over the data costs O(known cells · d_a·d_r + objects · |W|).
// The hinge loss of eq. 1 is solved by dual coordinate descent (0 ≤ α ≤ C,
// W = Σ α_i y_i φ_i); the squared-loss variant (kernel ridge on the closed
// world) by conjugate gradients preconditioned with its Kronecker part.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <unordered_set>

#include "absl/strings/str_cat.h"
#include "fit_support.h"
#include "kernels.h"
#include "roar/common/status.h"
#include "roar/learners/learner.h"

namespace roar::learners {
namespace {

using internal::ByteReader;
using internal::ByteWriter;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void WriteMatrix(ByteWriter& w, const Eigen::MatrixXd& m) {
  w.Pod<int64_t>(m.rows());
  w.Pod<int64_t>(m.cols());
  w.Doubles(std::span<const double>(m.data(), static_cast<size_t>(m.size())));
}
bool ReadMatrix(ByteReader& r, Eigen::MatrixXd* m) {
  const auto rows = r.Pod<int64_t>(), cols = r.Pod<int64_t>();
  std::vector<double> v = r.Doubles();
  if (!r.ok() || rows < 0 || cols < 0 || static_cast<int64_t>(v.size()) != rows * cols)
    return false;
  *m = Eigen::Map<Eigen::MatrixXd>(v.data(), rows, cols);
  return true;
}

// A fitted max-margin model: per-mode feature maps and the primal operator.
class MaxMarginModel final : public Model {
 public:
  MaxMarginModel(Common common, Params params, Eigen::MatrixXd fo, Eigen::MatrixXd fa,
                 Eigen::MatrixXd fr, Eigen::MatrixXd w)
      : params_(std::move(params)),
        fo_(std::move(fo)),
        fa_(std::move(fa)),
        fr_(std::move(fr)),
        w_(std::move(w)) {
    this->common() = std::move(common);
  }

  std::string learner() const override { return "mmr"; }
  Params params() const override { return params_; }
  const Vocabulary& vocabulary() const override { return common().vocabulary; }

  // Groups cells that share (object, action), (action, role) or the object,
  // whichever is cheapest, so that ranking all roles or all objects of a
  // query costs one contraction of W plus one short dot product per cell.
  void Decide(std::span<const CellKey> cells, std::span<double> out) const override {
    const Eigen::Index d_o = fo_.cols(), da = fa_.cols(), dr = fr_.cols();
    const auto size = static_cast<double>(w_.size());
    auto oa = [&](size_t i) { return std::pair(cells[i].object, cells[i].action); };
    auto ar = [&](size_t i) { return std::pair(cells[i].action, cells[i].role); };
    auto ob = [&](size_t i) { return cells[i].object; };
    auto sorted = [&](auto key) {
      std::vector<size_t> v(cells.size());
      std::iota(v.begin(), v.end(), 0);
      std::sort(v.begin(), v.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
      size_t g = 0;
      for (size_t i = 0; i < v.size(); ++i) g += (i == 0 || key(v[i]) != key(v[i - 1]));
      return std::pair(std::move(v), static_cast<double>(g));
    };
    const double n = static_cast<double>(cells.size());
    auto [by_oa, g_oa] = sorted(oa);
    auto [by_ar, g_ar] = sorted(ar);
    auto [by_o, g_o] = sorted(ob);
    const double c_oa = g_oa * size + n * static_cast<double>(dr);
    const double c_ar = g_ar * size + n * static_cast<double>(d_o);
    const double c_o = g_o * size + n * static_cast<double>(da * dr);
    Eigen::VectorXd row, m;
    if (c_oa <= c_ar && c_oa <= c_o) {
      for (size_t i = 0; i < by_oa.size(); ++i) {
        const CellKey& k = cells[by_oa[i]];
        if (i == 0 || oa(by_oa[i]) != oa(by_oa[i - 1])) {
          row.noalias() = w_.transpose() * fo_.row(k.object).transpose();
          Eigen::Map<const RowMat> mm(row.data(), da, dr);
          m.noalias() = mm.transpose() * fa_.row(k.action).transpose();  // d_r
        }
        out[by_oa[i]] = fr_.row(k.role).dot(m);
      }
    } else if (c_ar <= c_o) {
      Eigen::VectorXd kron(da * dr);
      for (size_t i = 0; i < by_ar.size(); ++i) {
        const CellKey& k = cells[by_ar[i]];
        if (i == 0 || ar(by_ar[i]) != ar(by_ar[i - 1])) {
          for (Eigen::Index j = 0; j < da; ++j) {
            kron.segment(j * dr, dr) = fa_(k.action, j) * fr_.row(k.role).transpose();
          }
          m.noalias() = w_ * kron;  // d_o
        }
        out[by_ar[i]] = fo_.row(k.object).dot(m);
      }
    } else {
      for (size_t i = 0; i < by_o.size(); ++i) {
        const CellKey& k = cells[by_o[i]];
        if (i == 0 || ob(by_o[i]) != ob(by_o[i - 1])) {
          row.noalias() = w_.transpose() * fo_.row(k.object).transpose();
        }
        Eigen::Map<const RowMat> mm(row.data(), da, dr);
        out[by_o[i]] = fa_.row(k.action).dot(mm * fr_.row(k.role).transpose());
      }
    }
  }

 protected:
  void SerializePayload(std::string* out) const override {
    ByteWriter w(out);
    WriteMatrix(w, fo_);
    WriteMatrix(w, fa_);
    WriteMatrix(w, fr_);
    WriteMatrix(w, w_);
  }

 private:
  Params params_;
  Eigen::MatrixXd fo_, fa_, fr_, w_;
};

// Training data grouped by object row.
struct Rows {
  std::vector<int32_t> objects;  // rows with cells
  std::vector<size_t> begin;     // cells of row i: [begin[i], begin[i+1])
  std::vector<int32_t> action, role;
  std::vector<double> y, weight;
};

Rows GroupByObject(std::vector<std::tuple<int32_t, int32_t, int32_t, double, double>> cells) {
  std::sort(cells.begin(), cells.end());
  Rows rows;
  for (size_t i = 0; i < cells.size(); ++i) {
    const auto& [o, a, r, y, w] = cells[i];
    if (rows.objects.empty() || rows.objects.back() != o) {
      rows.objects.push_back(o);
      rows.begin.push_back(i);
    }
    rows.action.push_back(a);
    rows.role.push_back(r);
    rows.y.push_back(y);
    rows.weight.push_back(w);
  }
  rows.begin.push_back(cells.size());
  return rows;
}

struct MmrConfig {
  std::string loss;
  internal::KernelOptions kernel;
  double absent_weight, lambda, c;
  int epochs, negatives, cg_iterations;
};

// What a fit's parameters say, read by the one rule that Fit and CheckParams
// share: ranges, choices, and solver=dual only with loss=hinge.
struct MmrSettings {
  MmrConfig cfg;
  std::string solver, calibration;
  double object_offset = 1.0, action_mu = 0.8;
  Params used;  // the parameters as used, defaults filled in
};

absl::StatusOr<MmrSettings> ReadSettings(const Params& params, TensorKind kind) {
  internal::ParamReader pr(params);
  MmrSettings s;
  MmrConfig& cfg = s.cfg;
  cfg.loss = pr.Choice("loss", "hinge", {"hinge", "squared"});
  cfg.kernel.rank = pr.Int("rank", 256, 1, 4096);
  cfg.kernel.mu = pr.Double("mu", 0.2, 0.0, 1.0);
  cfg.kernel.power = pr.Int("power", 2, 1, 8);
  cfg.kernel.marginal_weight = pr.Double("marginal_weight", 1.0, 0.0, 1e6);
  cfg.kernel.feature_weight = pr.Double("feature_weight", 1.0, 0.0, 1e6);
  cfg.kernel.lexicon_weight = pr.Double("lexicon_weight", 1.0, 0.0, 1e6);
  cfg.kernel.other_side = pr.Double("other_side", 1.0, 0.0, 1e6);
  cfg.kernel.neighbour_weight = pr.Double("neighbour_weight", 3.0, 0.0, 1e6);
  cfg.absent_weight = pr.Double("absent_weight", 0.1, 0.0, 1.0);
  cfg.lambda = pr.Double("lambda", 0.1, 1e-9, 1e9);
  cfg.c = pr.Double("C", 1.0, 1e-9, 1e9);
  cfg.epochs = pr.Int("epochs", 5, 1, 10000);
  cfg.negatives = pr.Int("negatives", 20, 0, 1000);
  cfg.cg_iterations = pr.Int("cg_iterations", 12, 1, 10000);
  s.solver = pr.Choice("solver", "lowrank", {"lowrank", "dual"});
  s.object_offset = pr.Double("object_offset", kind == TensorKind::kGraph ? 0.0 : 1.0, 0.0, 100.0);
  s.action_mu = pr.Double("action_mu", 0.8, 0.0, 1.0);
  s.calibration = pr.Choice("calibration", "holdout", {"holdout", "train"});
  ROAR_RETURN_IF_ERROR(pr.Finish());
  if (s.solver == "dual" && cfg.loss != "hinge") {
    return absl::InvalidArgumentError("parameter solver=dual: needs loss=hinge");
  }
  s.used = pr.used();
  return s;
}

class MaxMarginLearner final : public Learner {
 public:
  std::string name() const override { return "mmr"; }

  std::vector<std::pair<std::string, std::string>> ParamHelp() const override {
    return {
        {"solver",
         "lowrank (feature maps) or dual (full kernel matrix, a baseline); default lowrank"},
        {"calibration",
         "holdout (score mapping fitted on withheld cells) or train; default holdout"},
        {"loss", "hinge (eq. 1) or squared (kernel ridge); default hinge"},
        {"rank", "feature-map dimension per mode; default 256"},
        {"mu", "identity weight in the object and role kernels; default 0.2"},
        {"action_mu", "identity weight in the action kernel; default 0.8"},
        {"object_offset",
         "constant added to the object kernel (action base rates); default 1, graphs 0"},
        {"neighbour_weight", "graphs: weight of an entity's neighbours in its profile; default 3"},
        {"other_side",
         "graphs: weight of the other side's blocks in the head and tail kernels; default 1"},
        {"power", "element-wise power of the profile cosine; default 2"},
        {"marginal_weight", "weight of marginal counts in profiles; default 1"},
        {"feature_weight", "weight of object features in profiles; default 1"},
        {"lexicon_weight", "weight of lexical object features (lex:...) in profiles; default 1"},
        {"absent_weight", "weight of unobserved cells (closed world); default 0.1"},
        {"lambda", "ridge strength (squared loss); default 0.1"},
        {"C", "box bound of the dual (hinge); default 1"},
        {"epochs", "dual coordinate descent passes (hinge); default 5"},
        {"negatives", "unobserved cells sampled per known cell (hinge); default 20"},
        {"cg_iterations", "conjugate gradient iterations (squared); default 12"}};
  }

  absl::Status CheckParams(const Params& params) const override {
    return ReadSettings(params, TensorKind::kAffordance).status();
  }

  std::vector<Params> ParamGrid(const RelationTensor& tensor) const override {
    // With lexical features, each kernel shape also with the lexical block
    // off, light and strong: the data decide whether the lexicon helps.
    if (internal::HasLexicalFeatures(tensor)) {
      return internal::CrossWith(ShapeGrid(tensor), "lexicon_weight", {"0", "3", "10"});
    }
    return ShapeGrid(tensor);
  }

  static std::vector<Params> ShapeGrid(const RelationTensor& tensor) {
    std::vector<Params> grid;
    const bool features = internal::HasOtherFeatures(tensor);
    // The hinge loss of eq. 1 and its squared-loss variant, each with a few
    // kernel shapes: in graphs how alike the head and tail kernels are and
    // how much the relation kernel leans on identity; elsewhere the
    // closed-world weight.
    if (tensor.kind() == TensorKind::kGraph) {
      grid.push_back(Params{{"loss", "hinge"}, {"other_side", "0.5"}});
      grid.push_back(Params{{"loss", "squared"}, {"other_side", "1"}});
      for (const char* amu : {"0.5", "0.8"}) {
        grid.push_back(Params{{"loss", "squared"}, {"other_side", "0.5"}, {"action_mu", amu}});
      }
      return grid;
    }
    if (features) {
      // Novel objects are known by their features: how local the object
      // kernel is (power) and how much the features count in it.
      grid.push_back(Params{{"loss", "squared"}, {"power", "2"}, {"feature_weight", "2"}});
      grid.push_back(Params{{"loss", "squared"}, {"power", "4"}, {"feature_weight", "10"}});
      grid.push_back(Params{{"loss", "squared"}, {"power", "4"}, {"feature_weight", "30"}});
      grid.push_back(Params{{"loss", "hinge"}, {"power", "4"}, {"feature_weight", "10"}});
      return grid;
    }
    for (const char* loss : {"hinge", "squared"}) {
      for (const char* w : {"0.05", "0.3"}) {
        grid.push_back(Params{{"loss", loss}, {"absent_weight", w}});
      }
    }
    return grid;
  }

  absl::StatusOr<std::unique_ptr<Model>> Fit(const RelationTensor& tensor,
                                             const FitOptions& options) const override {
    ROAR_RETURN_IF_ERROR(internal::CheckTrainable(tensor));
    ROAR_ASSIGN_OR_RETURN(MmrSettings settings, ReadSettings(options.params, tensor.kind()));
    MmrConfig& cfg = settings.cfg;
    const std::string& solver = settings.solver;
    const std::string& calibration = settings.calibration;
    cfg.kernel.seed = options.seed;
    if (solver == "dual") {
      // Baseline: the exact kernels (full-rank feature maps) and the dual
      // solved over the full kernel matrix of the training cells.
      if (std::max({tensor.objects().size(), tensor.actions().size(), tensor.roles().size()}) >
          5000) {
        return absl::InvalidArgumentError("solver=dual needs at most 5000 entities per mode");
      }
      cfg.kernel.rank = 5000;
      cfg.kernel.max_exact = 5000;
    }
    internal::KernelOptions object_kernel = cfg.kernel;
    object_kernel.offset = settings.object_offset;
    internal::KernelOptions action_kernel = cfg.kernel;
    action_kernel.mu = settings.action_mu;

    internal::Report(options, 0.0, "building mode kernels");
    const std::span<const Cell> cells(tensor.cells());
    Eigen::MatrixXd fo = internal::FeatureMap(
        internal::Profiles(tensor, cells, internal::Mode::kObject, object_kernel), object_kernel);
    ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));
    Eigen::MatrixXd fa = internal::FeatureMap(
        internal::Profiles(tensor, cells, internal::Mode::kAction, action_kernel), action_kernel);
    Eigen::MatrixXd fr =
        tensor.kind() == TensorKind::kGraph && cfg.kernel.other_side == 1.0
            ? fo
            : internal::FeatureMap(
                  internal::Profiles(tensor, cells, internal::Mode::kRole, cfg.kernel), cfg.kernel);
    ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));

    // Rows that have known cells take part in the closed world.
    std::vector<char> observed(static_cast<size_t>(tensor.objects().size()), 0);
    for (const Cell& c : cells) observed[static_cast<size_t>(c.key.object)] = 1;
    // Rotate each map so that its Gram over the closed world is diagonal;
    // the Kronecker part of the squared loss is then a diagonal scaling.
    auto rotate = [](Eigen::MatrixXd& f, const Eigen::MatrixXd& gram) {
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
      f = f * eig.eigenvectors();
      return Eigen::VectorXd(eig.eigenvalues().cwiseMax(0.0));
    };
    Eigen::MatrixXd fo_obs = fo;
    for (Eigen::Index i = 0; i < fo.rows(); ++i) {
      if (!observed[static_cast<size_t>(i)]) fo_obs.row(i).setZero();
    }
    const Eigen::VectorXd so = rotate(fo, fo_obs.transpose() * fo_obs);
    const Eigen::VectorXd sa = rotate(fa, fa.transpose() * fa);
    const Eigen::VectorXd sr = rotate(fr, fr.transpose() * fr);

    const Eigen::Index d_o = fo.cols(), da = fa.cols(), dr = fr.cols();
    Eigen::MatrixXd w = Eigen::MatrixXd::Zero(d_o, da * dr);
    std::mt19937_64 rng(options.seed);

    std::vector<std::tuple<int32_t, int32_t, int32_t, double, double>> train;
    for (const Cell& c : cells) {
      train.emplace_back(c.key.object, c.key.action, c.key.role, c.score, c.weight);
    }
    if (cfg.loss == "squared") {
      ROAR_RETURN_IF_ERROR(
          SolveSquared(GroupByObject(train), fo, fa, fr, so, sa, sr, cfg, options, &w));
    } else {
      // Sample unobserved cells of observed rows as the closed world's negatives.
      std::unordered_set<uint64_t> known;
      for (const Cell& c : cells) known.insert(PackKey(c.key));
      std::vector<int32_t> row_count(static_cast<size_t>(tensor.objects().size()), 0);
      for (const Cell& c : cells) ++row_count[static_cast<size_t>(c.key.object)];
      std::uniform_int_distribution<int32_t> pick_a(0, tensor.actions().size() - 1),
          pick_r(0, tensor.roles().size() - 1);
      const double grid = static_cast<double>(tensor.actions().size()) * tensor.roles().size();
      for (int32_t o = 0; o < tensor.objects().size(); ++o) {
        const int32_t have = row_count[static_cast<size_t>(o)];
        if (have == 0) continue;
        const auto want = static_cast<int64_t>(
            std::min<double>(static_cast<double>(have) * cfg.negatives, (grid - have) * 0.5));
        for (int64_t n = 0, tries = 0; n < want && tries < 20 * want + 20; ++tries) {
          CellKey k{o, pick_a(rng), pick_r(rng)};
          if (known.insert(PackKey(k)).second) {
            train.emplace_back(o, k.action, k.role, 0.0, cfg.absent_weight);
            ++n;
          }
        }
      }
      if (solver == "dual") {
        ROAR_RETURN_IF_ERROR(SolveDual(GroupByObject(train), fo, fa, fr, cfg, options, rng, &w));
      } else {
        ROAR_RETURN_IF_ERROR(SolveHinge(GroupByObject(train), fo, fa, fr, cfg, options, rng, &w));
      }
    }

    auto common = internal::MakeCommon(tensor);
    auto model = std::make_unique<MaxMarginModel>(std::move(common), settings.used, std::move(fo),
                                                  std::move(fa), std::move(fr), std::move(w));
    ROAR_RETURN_IF_ERROR(internal::Calibrate(*this, tensor, options, calibration, *model));
    internal::Report(options, 1.0, "done");
    return model;
  }

  absl::StatusOr<std::unique_ptr<Model>> Load(std::string_view payload,
                                              Model::Common common) const override {
    ByteReader r(payload);
    Eigen::MatrixXd fo, fa, fr, w;
    if (!ReadMatrix(r, &fo) || !ReadMatrix(r, &fa) || !ReadMatrix(r, &fr) || !ReadMatrix(r, &w) ||
        !r.done() || fo.rows() != static_cast<Eigen::Index>(common.vocabulary.objects.size()) ||
        fa.rows() != static_cast<Eigen::Index>(common.vocabulary.actions.size()) ||
        fr.rows() != static_cast<Eigen::Index>(common.vocabulary.roles.size()) ||
        w.rows() != fo.cols() || w.cols() != fa.cols() * fr.cols()) {
      return absl::InvalidArgumentError("corrupt mmr model payload");
    }
    return std::make_unique<MaxMarginModel>(std::move(common), Params{}, std::move(fo),
                                            std::move(fa), std::move(fr), std::move(w));
  }

 private:
  // Known-cell part of the squared-loss operator: out += Σ c_i (φ_iᵀW) φ_i
  // with c_i = coef(i), or the right-hand side Σ c_i φ_i when `w` is null.
  static void KnownPass(const Rows& rows, const Eigen::MatrixXd& fo, const Eigen::MatrixXd& fa,
                        const Eigen::MatrixXd& fr, const Eigen::MatrixXd* w,
                        const std::vector<double>& coef, int threads, Eigen::MatrixXd* out) {
    const Eigen::Index d_o = fo.cols(), da = fa.cols(), dr = fr.cols();
    const size_t nrows = rows.objects.size();
    std::vector<Eigen::MatrixXd> partial(static_cast<size_t>(std::max(threads, 1)));
    internal::ParallelFor(threads, nrows, [&](size_t lo, size_t hi, int t) {
      Eigen::MatrixXd& acc = partial[static_cast<size_t>(t)];
      acc = Eigen::MatrixXd::Zero(d_o, da * dr);
      constexpr size_t kChunk = 128;
      for (size_t c0 = lo; c0 < hi; c0 += kChunk) {
        const size_t c1 = std::min(hi, c0 + kChunk);
        const auto n = static_cast<Eigen::Index>(c1 - c0);
        Eigen::MatrixXd f(n, d_o);
        for (size_t i = c0; i < c1; ++i)
          f.row(static_cast<Eigen::Index>(i - c0)) = fo.row(rows.objects[i]);
        RowMat m;
        if (w) m = f * *w;  // n × d_a·d_r
        RowMat acc_rows = RowMat::Zero(n, da * dr);
        for (size_t i = c0; i < c1; ++i) {
          const auto ri = static_cast<Eigen::Index>(i - c0);
          Eigen::Map<RowMat> nrow(acc_rows.row(ri).data(), da, dr);
          for (size_t j = rows.begin[i]; j < rows.begin[i + 1]; ++j) {
            double s = coef[j];
            if (w) {
              Eigen::Map<const RowMat> mrow(m.row(ri).data(), da, dr);
              s *= fa.row(rows.action[j]).dot(mrow * fr.row(rows.role[j]).transpose());
            }
            nrow.noalias() += s * fa.row(rows.action[j]).transpose() * fr.row(rows.role[j]);
          }
        }
        acc.noalias() += f.transpose() * acc_rows;
      }
    });
    for (const auto& p : partial) {
      if (p.size() > 0) *out += p;
    }
  }

  static absl::Status SolveSquared(const Rows& rows, const Eigen::MatrixXd& fo,
                                   const Eigen::MatrixXd& fa, const Eigen::MatrixXd& fr,
                                   const Eigen::VectorXd& so, const Eigen::VectorXd& sa,
                                   const Eigen::VectorXd& sr, const MmrConfig& cfg,
                                   const FitOptions& options, Eigen::MatrixXd* w) {
    const Eigen::Index d_o = fo.cols(), da = fa.cols(), dr = fr.cols();
    // Diagonal of the Kronecker part: absent_weight · s_o ⊗ s_a ⊗ s_r + λ.
    Eigen::MatrixXd diag(d_o, da * dr);
    for (Eigen::Index i = 0; i < d_o; ++i) {
      for (Eigen::Index j = 0; j < da; ++j) {
        for (Eigen::Index k = 0; k < dr; ++k) {
          diag(i, j * dr + k) = cfg.absent_weight * so(i) * sa(j) * sr(k) + cfg.lambda;
        }
      }
    }
    std::vector<double> rhs_coef(rows.y.size()), op_coef(rows.y.size());
    for (size_t j = 0; j < rows.y.size(); ++j) {
      rhs_coef[j] = rows.weight[j] * rows.y[j];
      op_coef[j] = rows.weight[j] - cfg.absent_weight;
    }
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(d_o, da * dr);
    KnownPass(rows, fo, fa, fr, nullptr, rhs_coef, options.threads, &b);
    auto apply = [&](const Eigen::MatrixXd& x) {
      Eigen::MatrixXd y = diag.cwiseProduct(x);
      KnownPass(rows, fo, fa, fr, &x, op_coef, options.threads, &y);
      return y;
    };
    // Preconditioned conjugate gradients from the Kronecker-only solution.
    Eigen::MatrixXd x = b.cwiseQuotient(diag);
    Eigen::MatrixXd r = b - apply(x);
    Eigen::MatrixXd z = r.cwiseQuotient(diag);
    Eigen::MatrixXd p = z;
    double rz = (r.array() * z.array()).sum();
    const double bnorm = std::max(b.norm(), 1e-300);
    for (int it = 0; it < cfg.cg_iterations; ++it) {
      ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));
      if (r.norm() / bnorm < 1e-3) break;
      const Eigen::MatrixXd ap = apply(p);
      const double alpha = rz / std::max((p.array() * ap.array()).sum(), 1e-300);
      x += alpha * p;
      r -= alpha * ap;
      z = r.cwiseQuotient(diag);
      const double rz_next = (r.array() * z.array()).sum();
      p = z + (rz_next / std::max(rz, 1e-300)) * p;
      rz = rz_next;
      internal::Report(options, 0.1 + 0.85 * (it + 1) / cfg.cg_iterations,
                       absl::StrCat("conjugate gradients ", it + 1, "/", cfg.cg_iterations));
    }
    *w = std::move(x);
    return absl::OkStatus();
  }

  // The hinge dual by coordinate descent over the full kernel matrix
  // K_ij = K_o K_a K_r of the training cells (O(n²) per pass), then W from
  // the dual coefficients with the exact feature maps.
  static absl::Status SolveDual(const Rows& rows, const Eigen::MatrixXd& fo,
                                const Eigen::MatrixXd& fa, const Eigen::MatrixXd& fr,
                                const MmrConfig& cfg, const FitOptions& options,
                                std::mt19937_64& rng, Eigen::MatrixXd* w) {
    const Eigen::MatrixXd ko = fo * fo.transpose(), ka = fa * fa.transpose(),
                          kr = fr * fr.transpose();
    const size_t n = rows.y.size();
    std::vector<int32_t> obj(n);
    for (size_t i = 0; i + 1 < rows.begin.size(); ++i) {
      for (size_t j = rows.begin[i]; j < rows.begin[i + 1]; ++j) obj[j] = rows.objects[i];
    }
    std::vector<double> alpha(n, 0.0), f(n, 0.0), y(n);
    for (size_t i = 0; i < n; ++i) y[i] = rows.y[i] >= 0.5 ? 1.0 : -1.0;
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    for (int epoch = 0; epoch < cfg.epochs; ++epoch) {
      std::shuffle(order.begin(), order.end(), rng);
      size_t done = 0;
      for (size_t i : order) {
        if (++done % 1024 == 0) ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));
        const int32_t oi = obj[i], ai = rows.action[i], ri = rows.role[i];
        const double q = ko(oi, oi) * ka(ai, ai) * kr(ri, ri);
        if (q <= 1e-300) continue;
        const double next =
            std::clamp(alpha[i] - (y[i] * f[i] - 1.0) / q, 0.0, cfg.c * rows.weight[i]);
        const double delta = (next - alpha[i]) * y[i];
        if (delta == 0.0) continue;
        alpha[i] = next;
        for (size_t j = 0; j < n; ++j) {
          f[j] += delta * ko(oi, obj[j]) * ka(ai, rows.action[j]) * kr(ri, rows.role[j]);
        }
      }
      internal::Report(options, 0.1 + 0.85 * (epoch + 1) / cfg.epochs,
                       absl::StrCat("full-kernel dual epoch ", epoch + 1, "/", cfg.epochs));
    }
    std::vector<double> coef(n);
    for (size_t i = 0; i < n; ++i) coef[i] = alpha[i] * y[i];
    KnownPass(rows, fo, fa, fr, nullptr, coef, options.threads, w);
    return absl::OkStatus();
  }

  static absl::Status SolveHinge(const Rows& rows, const Eigen::MatrixXd& fo,
                                 const Eigen::MatrixXd& fa, const Eigen::MatrixXd& fr,
                                 const MmrConfig& cfg, const FitOptions& options,
                                 std::mt19937_64& rng, Eigen::MatrixXd* w) {
    const Eigen::Index da = fa.cols(), dr = fr.cols();
    const Eigen::VectorXd na = fa.rowwise().squaredNorm(), nr = fr.rowwise().squaredNorm();
    std::vector<double> alpha(rows.y.size(), 0.0);
    std::vector<size_t> row_order(rows.objects.size());
    std::iota(row_order.begin(), row_order.end(), 0);
    std::vector<size_t> cell_order;
    Eigen::VectorXd m(da * dr), acc(da * dr);
    for (int epoch = 0; epoch < cfg.epochs; ++epoch) {
      ROAR_RETURN_IF_ERROR(internal::CheckStop(options.stop));
      std::shuffle(row_order.begin(), row_order.end(), rng);
      double change = 0;
      for (size_t ri : row_order) {
        const auto fo_row = fo.row(rows.objects[ri]);
        const double no = fo_row.squaredNorm();
        m.noalias() = w->transpose() * fo_row.transpose();
        acc.setZero();
        Eigen::Map<RowMat> mm(m.data(), da, dr), aa(acc.data(), da, dr);
        cell_order.resize(rows.begin[ri + 1] - rows.begin[ri]);
        std::iota(cell_order.begin(), cell_order.end(), rows.begin[ri]);
        std::shuffle(cell_order.begin(), cell_order.end(), rng);
        bool any = false;
        for (size_t j : cell_order) {
          const double y = rows.y[j] >= 0.5 ? 1.0 : -1.0;
          const double cap = cfg.c * rows.weight[j];
          const auto a_row = fa.row(rows.action[j]);
          const auto r_row = fr.row(rows.role[j]);
          const double q = no * na(rows.action[j]) * nr(rows.role[j]);
          if (q <= 1e-300) continue;
          const double g = y * a_row.dot(mm * r_row.transpose()) - 1.0;
          const double next = std::clamp(alpha[j] - g / q, 0.0, cap);
          const double delta = (next - alpha[j]) * y;
          if (delta == 0.0) continue;
          change += std::abs(next - alpha[j]);
          alpha[j] = next;
          mm.noalias() += (delta * no) * a_row.transpose() * r_row;
          aa.noalias() += delta * a_row.transpose() * r_row;
          any = true;
        }
        if (any) w->noalias() += fo_row.transpose() * acc.transpose();
      }
      internal::Report(options, 0.1 + 0.85 * (epoch + 1) / cfg.epochs,
                       absl::StrCat("dual coordinate descent epoch ", epoch + 1, "/", cfg.epochs));
      if (change < 1e-6) break;
    }
    return absl::OkStatus();
  }
};

const bool kRegistered =
    RegisterLearner("mmr", [] { return std::make_unique<MaxMarginLearner>(); });

}  // namespace
}  // namespace roar::learners
