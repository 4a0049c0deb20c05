// Profile kernels and their feature maps.
#include "kernels.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>
#include <random>
#include <vector>

#include "roar/learners/lexicon.h"

namespace roar::learners::internal {
namespace {

using SparseRows = Eigen::SparseMatrix<double, Eigen::RowMajor>;

// One block of a profile: (entity, column in block, value).
struct Block {
  int64_t width = 0;
  double weight = 1.0;
  std::vector<Eigen::Triplet<double>> entries;
};

// Appends normalised blocks side by side and normalises each row.
SparseRows Assemble(int64_t rows, std::deque<Block>& blocks) {
  std::vector<Eigen::Triplet<double>> all;
  int64_t offset = 0;
  for (Block& b : blocks) {
    // Sum duplicates first, then normalise each row of the block.
    SparseRows m(rows, std::max<int64_t>(b.width, 1));
    m.setFromTriplets(b.entries.begin(), b.entries.end());
    for (int64_t r = 0; r < rows; ++r) {
      const double n = m.row(r).norm();
      if (n <= 0) continue;
      const double s = std::sqrt(b.weight) / n;
      for (SparseRows::InnerIterator it(m, r); it; ++it) {
        all.emplace_back(r, offset + it.col(), it.value() * s);
      }
    }
    offset += std::max<int64_t>(b.width, 1);
  }
  SparseRows p(rows, std::max<int64_t>(offset, 1));
  p.setFromTriplets(all.begin(), all.end());
  for (int64_t r = 0; r < rows; ++r) {
    const double n = p.row(r).norm();
    if (n > 0) p.row(r) /= n;
  }
  return p;
}

// mu·[same entity] + (1 − mu)·cos^q; C^q stays PSD for integer q by the
// Schur product theorem.
double Shape(double cosine, bool same, const KernelOptions& o) {
  return (1.0 - o.mu) * std::pow(cosine, o.power) + (same ? o.mu : 0.0) + o.offset;
}

}  // namespace

SparseRows Profiles(const RelationTensor& tensor, std::span<const Cell> cells, Mode mode,
                    const KernelOptions& options) {
  const int64_t no = tensor.objects().size(), na = tensor.actions().size(),
                nr = tensor.roles().size();
  const bool graph = tensor.kind() == TensorKind::kGraph;
  // In a graph the tail kernel is the head kernel with the sides' weights swapped.
  const bool tail_side = graph && mode == Mode::kRole;
  if (tail_side) mode = Mode::kObject;
  const double head_w = tail_side ? options.other_side : 1.0;
  const double tail_w = tail_side ? 1.0 : options.other_side;
  const int64_t rows = mode == Mode::kObject ? no : mode == Mode::kAction ? na : nr;
  std::deque<Block> blocks;  // references to earlier blocks stay valid
  auto block = [&](int64_t width, double weight) -> Block& {
    blocks.push_back(Block{width, weight, {}});
    return blocks.back();
  };
  // Known negatives (score 0) count against, positives for.
  auto value = [](const Cell& c) { return 2.0 * c.score - 1.0; };
  if (mode == Mode::kObject) {
    Block& pair = block(na * nr, graph ? head_w : 1.0);
    Block& by_action = block(na, options.marginal_weight * (graph ? head_w : 1.0));
    for (const Cell& c : cells) {
      pair.entries.emplace_back(c.key.object, c.key.action * nr + c.key.role, value(c));
      by_action.entries.emplace_back(c.key.object, c.key.action, value(c));
    }
    if (graph) {
      Block& as_tail = block(no * na, tail_w);
      Block& tail_action = block(na, options.marginal_weight * tail_w);
      for (const Cell& c : cells) {
        as_tail.entries.emplace_back(c.key.role, c.key.object * na + c.key.action, value(c));
        tail_action.entries.emplace_back(c.key.role, c.key.action, value(c));
      }
      if (options.neighbour_weight > 0) {
        Block& near = block(no, options.neighbour_weight);
        std::vector<std::vector<int32_t>> adj(static_cast<size_t>(no));
        for (const Cell& c : cells) {
          if (c.score < 0.5) continue;
          adj[static_cast<size_t>(c.key.object)].push_back(c.key.role);
          adj[static_cast<size_t>(c.key.role)].push_back(c.key.object);
        }
        for (int32_t e = 0; e < no; ++e) {
          const auto& first = adj[static_cast<size_t>(e)];
          if (first.empty()) continue;
          near.entries.emplace_back(e, e, 1.0);
          for (int32_t x : first) {
            near.entries.emplace_back(e, x, 1.0);
          }
        }
      }
    }
    const int64_t nf = tensor.features().size();
    std::vector<bool> lexical(static_cast<size_t>(nf), false);
    bool any_lexical = false, any_other = false;
    for (int32_t f = 0; f < nf; ++f) {
      lexical[static_cast<size_t>(f)] = IsLexicalFeature(tensor.features().Name(f));
      (lexical[static_cast<size_t>(f)] ? any_lexical : any_other) = true;
    }
    if (any_other && options.feature_weight > 0) {
      // Standardise every feature over the objects that have it.
      std::vector<double> sum(static_cast<size_t>(nf), 0), sq(static_cast<size_t>(nf), 0),
          count(static_cast<size_t>(nf), 0);
      for (int32_t o = 0; o < no; ++o) {
        for (auto [f, v] : tensor.FeaturesOf(o)) {
          sum[static_cast<size_t>(f)] += v;
          sq[static_cast<size_t>(f)] += v * v;
          count[static_cast<size_t>(f)] += 1;
        }
      }
      Block& feat = block(nf, options.feature_weight);
      for (int32_t o = 0; o < no; ++o) {
        for (auto [f, v] : tensor.FeaturesOf(o)) {
          const auto fi = static_cast<size_t>(f);
          if (lexical[fi]) continue;
          const double mean = sum[fi] / count[fi];
          const double sd = std::sqrt(std::max(sq[fi] / count[fi] - mean * mean, 0.0));
          if (sd > 1e-12) feat.entries.emplace_back(o, f, (v - mean) / sd);
        }
      }
    }
    if (any_lexical && options.lexicon_weight > 0) {
      Block& lex = block(nf, options.lexicon_weight);
      for (int32_t o = 0; o < no; ++o) {
        for (auto [f, v] : tensor.FeaturesOf(o)) {
          if (lexical[static_cast<size_t>(f)]) lex.entries.emplace_back(o, f, v);
        }
      }
    }
  } else if (mode == Mode::kAction) {
    Block& pair = block(no * nr, 1.0);
    Block& by_object = block(no, options.marginal_weight);
    Block& by_role = block(nr, options.marginal_weight);
    for (const Cell& c : cells) {
      pair.entries.emplace_back(c.key.action, c.key.object * nr + c.key.role, value(c));
      by_object.entries.emplace_back(c.key.action, c.key.object, value(c));
      by_role.entries.emplace_back(c.key.action, c.key.role, value(c));
    }
  } else {
    Block& pair = block(no * na, 1.0);
    Block& by_action = block(na, options.marginal_weight);
    for (const Cell& c : cells) {
      pair.entries.emplace_back(c.key.role, c.key.object * na + c.key.action, value(c));
      by_action.entries.emplace_back(c.key.role, c.key.action, value(c));
    }
  }
  return Assemble(rows, blocks);
}

Eigen::MatrixXd ExactKernel(const SparseRows& profiles, const KernelOptions& options) {
  const Eigen::MatrixXd dense = Eigen::MatrixXd(profiles);
  Eigen::MatrixXd c = dense * dense.transpose();
  for (Eigen::Index i = 0; i < c.rows(); ++i) {
    for (Eigen::Index j = 0; j < c.cols(); ++j) c(i, j) = Shape(c(i, j), i == j, options);
  }
  return c;
}

Eigen::MatrixXd FeatureMap(const SparseRows& profiles, const KernelOptions& options) {
  const Eigen::Index n = profiles.rows();
  const Eigen::Index rank = std::max<Eigen::Index>(1, std::min<Eigen::Index>(options.rank, n));
  if (n <= options.max_exact) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(ExactKernel(profiles, options));
    const Eigen::VectorXd& values = eig.eigenvalues();  // ascending
    const double top = std::max(values(n - 1), 1e-12);
    Eigen::Index d = 0;
    while (d < rank && values(n - 1 - d) > 1e-9 * top) ++d;
    d = std::max<Eigen::Index>(d, 1);
    Eigen::MatrixXd f(n, d);
    for (Eigen::Index k = 0; k < d; ++k) {
      f.col(k) = eig.eigenvectors().col(n - 1 - k) * std::sqrt(std::max(values(n - 1 - k), 0.0));
    }
    return f;
  }
  // Nyström: landmarks among entities with a profile, K ≈ K_nL K_LL⁻¹ K_Ln.
  std::vector<Eigen::Index> candidates;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (profiles.row(i).nonZeros() > 0) candidates.push_back(i);
  }
  if (candidates.empty()) candidates.push_back(0);
  std::mt19937_64 rng(options.seed);
  std::shuffle(candidates.begin(), candidates.end(), rng);
  const auto m = static_cast<Eigen::Index>(std::min<size_t>(
      candidates.size(), static_cast<size_t>(std::max<Eigen::Index>(2 * rank, 128))));
  candidates.resize(static_cast<size_t>(m));
  Eigen::MatrixXd landmarks(m, profiles.cols());
  for (Eigen::Index j = 0; j < m; ++j)
    landmarks.row(j) = profiles.row(candidates[static_cast<size_t>(j)]);
  Eigen::MatrixXd knl = profiles * landmarks.transpose();  // n × m cosines
  for (Eigen::Index j = 0; j < m; ++j) {
    const Eigen::Index self = candidates[static_cast<size_t>(j)];
    for (Eigen::Index i = 0; i < n; ++i) knl(i, j) = Shape(knl(i, j), i == self, options);
  }
  Eigen::MatrixXd kll(m, m);
  for (Eigen::Index j = 0; j < m; ++j) kll.row(j) = knl.row(candidates[static_cast<size_t>(j)]);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (kll + kll.transpose()));
  const Eigen::VectorXd& values = eig.eigenvalues();
  const double top = std::max(values(m - 1), 1e-12);
  Eigen::Index d = 0;
  while (d < std::min(rank, m) && values(m - 1 - d) > 1e-8 * top) ++d;
  d = std::max<Eigen::Index>(d, 1);
  Eigen::MatrixXd proj(m, d);
  for (Eigen::Index k = 0; k < d; ++k) {
    proj.col(k) = eig.eigenvectors().col(m - 1 - k) / std::sqrt(std::max(values(m - 1 - k), 1e-12));
  }
  return knl * proj;
}

}  // namespace roar::learners::internal
