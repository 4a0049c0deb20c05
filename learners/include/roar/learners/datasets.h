// Loaders of the published data sets the learners are measured on.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/learners/evaluation.h"

namespace roar::learners {

// The situated part of Forbes et al. (2019), "Do neural language
// representations learn physical commonsense?", per object type: training
// objects' affordances (verb, role "null", score = share of `yes` among the
// annotations of that verb, weight = their number), test objects' labelled
// verbs (score 1 when `yes` outnumbers `no`, 0 when `no` does; ties are
// left out), and every object's properties (share of its annotations that
// have the property).
struct ForbesSituated {
  std::vector<NamedCell> train, test;
  std::vector<NamedFeature> features;
  std::vector<std::string> train_objects, test_objects;
  size_t ties = 0;  // test pairs left out because yes == no
};

// Reads object_splits.csv, situated-affordances-sampled.csv and
// situated-properties.csv from `dir`.
absl::StatusOr<ForbesSituated> LoadForbesSituated(const std::string& dir);

}  // namespace roar::learners
