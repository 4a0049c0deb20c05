// A latency histogram with fixed bucket bounds, as Prometheus exports one:
// the server's commit -> served times of its writes (read-your-writes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace roar::server {

struct LatencyHistogram {
  // Upper bounds in seconds, ascending; counts[i] counts the samples in
  // (bounds[i-1], bounds[i]], and counts.back() those above every bound.
  std::vector<double> bounds;
  std::vector<uint64_t> counts;
  uint64_t count = 0;
  double sum = 0;  // seconds

  // Counts one sample (counts must have bounds.size() + 1 entries).
  void Add(double seconds) {
    size_t i = 0;
    while (i < bounds.size() && seconds > bounds[i]) ++i;
    ++counts[i];
    ++count;
    sum += seconds;
  }

  // Seconds below which a share q (0..1) of the samples lie, interpolated
  // linearly within its bucket as Prometheus' histogram_quantile does (the
  // highest bound for samples above it); 0 without samples.
  double Quantile(double q) const {
    if (count == 0 || bounds.empty()) return 0;
    const double rank = q * static_cast<double>(count);
    uint64_t below = 0;
    for (size_t i = 0; i < bounds.size(); ++i) {
      if (static_cast<double>(below + counts[i]) >= rank) {
        const double lower = i == 0 ? 0 : bounds[i - 1];
        if (counts[i] == 0) return lower;
        return lower + (bounds[i] - lower) * (rank - static_cast<double>(below)) /
                           static_cast<double>(counts[i]);
      }
      below += counts[i];
    }
    return bounds.back();
  }
};

}  // namespace roar::server
