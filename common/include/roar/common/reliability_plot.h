// Reliability diagrams (calibration curves of predicted probabilities) written as PNG images.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace roar::common {

// One bin of a reliability diagram: predictions whose probability fell in [lower, upper).
struct ReliabilityBin {
  double lower = 0, upper = 0;  // the bin's probability range
  double mean_predicted = 0;    // weighted mean predicted probability in the bin
  double observed_rate = 0;     // weighted share of cells that hold in the bin
  double weight = 0;            // total weight of the bin's cells (0: empty bin)
  uint64_t count = 0;           // number of cells in the bin
};

// A curve of the diagram (a model, or the base-rate baseline).
struct ReliabilitySeries {
  std::string label;  // e.g. "model 3 (ha)", "base rate"
  std::vector<ReliabilityBin> bins;
  double ece = 0;  // expected calibration error, shown in the legend
};

// What a diagram shows: a title and one or more curves.
struct ReliabilityPlot {
  std::string title;                      // e.g. "THOR_U valid, 1,234 held-out cells"
  std::vector<ReliabilitySeries> series;  // drawn in distinct colours, first = main
};

// Draws the diagram (x: predicted probability, y: observed share, the diagonal of perfect
// calibration, each series as points joined by lines with point size growing with the bin's
// weight share, and below it a histogram of the first series' bin weights on a log-ish or
// linear scale), with a title, axis tick labels 0, 0.2, ..., 1, axis names and a legend
// "label  ECE 0.0xx" per series; writes an 8-bit RGB PNG of width x height pixels.
// INVALID_ARGUMENT for an empty plot, bins outside [0,1] or non-finite values (naming the
// series and bin) or an image smaller than 200x200 or larger than 10000x10000; INTERNAL
// naming the file when it cannot be written.
absl::Status WriteReliabilityPng(const ReliabilityPlot& plot, const std::string& path,
                                 int width = 800, int height = 900);

}  // namespace roar::common
