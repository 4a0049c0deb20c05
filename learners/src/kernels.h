// Per-mode kernels of the relation tensor, built from each entity's profile
// of known relations (as head and, in a graph, as tail), its marginal counts
// and its feature vector, and their low-rank feature maps (K ≈ F Fᵀ).
#pragma once

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <cstdint>
#include <span>
#include <stop_token>

#include "absl/status/statusor.h"
#include "roar/learners/tensor.h"

namespace roar::learners::internal {

// How the profile kernels are built.
struct KernelOptions {
  // Weight of the identity in K = mu·I + (1 − mu)·C^q (C: profile cosine).
  double mu = 0.2;
  // A constant added to every kernel value (K + c·11ᵀ stays PSD), so that
  // what holds for an action across all objects (its base rate) carries to
  // objects that are like no other.
  double offset = 0.0;
  // Element-wise power q of the cosine (sharpens similarity; keeps K PSD).
  int power = 1;
  // Weight of the marginal-count block and of the feature block of a profile,
  // relative to the pair block.
  double marginal_weight = 1.0;
  double feature_weight = 1.0;
  // Weight of the lexical block (features named "lex:...", from the
  // lexicon): kept as they are (a hypernym held or not), not standardised.
  double lexicon_weight = 1.0;
  // Graphs: weight of the neighbourhood block (the entity itself and every
  // entity it is related to), which makes an entity similar to its
  // neighbours so that relations compose (object → material → affordance).
  double neighbour_weight = 0.0;
  // Graphs: weight of the tail-side blocks in the head kernel and of the
  // head-side blocks in the tail kernel (1: one kernel for both sides).
  double other_side = 1.0;
  // Largest feature-map dimension per mode.
  int rank = 64;
  // Exact eigendecomposition up to this many entities, Nyström above.
  int max_exact = 1500;
  uint64_t seed = 1;
};

// The three modes.
enum class Mode { kObject = 0, kAction = 1, kRole = 2 };

// Row-normalised sparse profiles of every entity of `mode` (rows = entity ids),
// built from `cells`. In a kGraph tensor object and role modes are the same
// entities and get the same profiles (as head and as tail).
Eigen::SparseMatrix<double, Eigen::RowMajor> Profiles(const RelationTensor& tensor,
                                                      std::span<const Cell> cells, Mode mode,
                                                      const KernelOptions& options);

// The exact kernel matrix of `mode` (for small modes and baselines).
Eigen::MatrixXd ExactKernel(const Eigen::SparseMatrix<double, Eigen::RowMajor>& profiles,
                            const KernelOptions& options);

// A feature map F of the mode kernel (rows = entities): exact eigen features
// when small, Nyström with random landmarks otherwise; at most options.rank
// columns.
Eigen::MatrixXd FeatureMap(const Eigen::SparseMatrix<double, Eigen::RowMajor>& profiles,
                           const KernelOptions& options);

}  // namespace roar::learners::internal
