// Calibration of predicted probabilities: the labelled held-out cells they
// are judged on (withheld known cells and a weighted sample of unobserved
// ones), log-loss, Brier score, expected calibration error and reliability
// bins, and the per-column base rate every model is compared with.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "roar/common/reliability_plot.h"
#include "roar/learners/tensor.h"

namespace roar::learners {

// One reliability bin (the cells whose probability fell in [lower, upper)),
// the type the reliability diagram draws.
using CalibrationBin = common::ReliabilityBin;

// How well probabilities fit labels, weighted: log-loss (natural log, each
// probability kept within [1e-6, 1 - 1e-6]), Brier score and expected
// calibration error over ten equal-width bins, Σ_b (W_b / W) |mean p_b − rate_b|.
// Labels are scores in [0, 1] (soft labels allowed). NaN figures for no cells.
struct CalibrationReport {
  double log_loss = 0, brier = 0, ece = 0;
  double positive_weight = 0, negative_weight = 0;  // labels >= 0.5 and below
  size_t cells = 0;
  std::vector<CalibrationBin> bins;
};
CalibrationReport MeasureCalibration(std::span<const double> probabilities,
                                     std::span<const double> labels,
                                     std::span<const double> weights, int bins = 10);

// The weight each unobserved cell gets when calibrating and judging
// probabilities: under the closed world an unobserved cell is a negative,
// counted as half a withheld known cell — some of them hold — when a tenth of
// the known cells is withheld (chosen on THOR_U's validation split among 1,
// 0.5 and 0.25 for the lowest ECE; see README "Calibration").
inline constexpr double kUnobservedWeight = 0.5;
// The withheld share the probabilities refer to: whatever share a fit
// withholds (a tenth, a fifth per fold, 5,000 cells of a large tensor), the
// unobserved cells are weighted by share / kReferenceShare, so that every
// path gives the same probabilities (and the base rate means the same).
inline constexpr double kReferenceShare = 0.1;

// Labelled cells a fit did not see. Known cells the fit withheld keep their
// score as label and their weight; unobserved cells — in the columns that
// hold a known cell, of every object — are sampled uniformly as negatives,
// each weighted kUnobservedWeight × (withheld share / kReferenceShare) ×
// (unobserved cells) / (sampled ones), so that together they stand for all of
// them at the weight the reference share gives them.
struct HeldOutCells {
  std::vector<CellKey> keys;
  std::vector<double> labels, weights;
  size_t known = 0, known_positive = 0, known_negative = 0;
  size_t unobserved_sampled = 0;
  double unobserved_total = 0;  // unobserved cells the sample stands for
};
// `held[i]` marks the withheld cells of `full` (their share of its cells is
// the withheld share); at most `max_unobserved` unobserved cells are sampled.
HeldOutCells SampleHeldOut(const RelationTensor& full, std::span<const char> held,
                           size_t max_unobserved, uint64_t seed);

// The no-model baseline: the probability that a cell of column (action, role)
// holds, on the scale of the held-out cells (kReferenceShare of the known
// cells against every unobserved one), estimated on `train` as
// (s·positive weight + 1) / (s·known weight + kUnobservedWeight·unobserved + 2)
// with s = kReferenceShare — one pseudo-cell of each label.
std::function<double(const CellKey&)> BaseRate(const RelationTensor& train);

}  // namespace roar::learners
