// Small tensors with a known answer for the learner tests: objects fall into
// groups, each group holds the relations of its own block of (action, role)
// columns (a planted rank-`groups` structure); some of those cells are
// withheld and must be predicted.
#pragma once

#include <gtest/gtest.h>

#include <random>
#include <stop_token>
#include <string>
#include <vector>

#include "roar/learners/evaluation.h"
#include "roar/learners/learner.h"
#include "roar/learners/tensor.h"

namespace roar::learners::testing {

struct Planted {
  RelationTensor tensor;
  std::vector<CellKey> held_true;   // withheld cells that hold
  std::vector<CellKey> held_false;  // cells that do not hold
};

// `groups` groups of `per_group` objects; `actions` actions × 2 roles; the
// cell (o, a, r) holds when a % groups == group(o). A fraction `held` of the
// true cells is withheld.
inline Planted MakePlanted(int groups = 3, int per_group = 12, int actions = 9, double held = 0.15,
                           uint64_t seed = 11) {
  Planted p;
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution withhold(held);
  const int roles = 2;
  for (int g = 0; g < groups; ++g) {
    for (int i = 0; i < per_group; ++i)
      p.tensor.AddObject("obj" + std::to_string(g * per_group + i));
  }
  for (int a = 0; a < actions; ++a) p.tensor.AddAction("act" + std::to_string(a));
  for (int r = 0; r < roles; ++r) p.tensor.AddRole("role" + std::to_string(r));
  for (int o = 0; o < groups * per_group; ++o) {
    for (int a = 0; a < actions; ++a) {
      for (int r = 0; r < roles; ++r) {
        const CellKey k{o, a, r};
        if (a % groups != o / per_group) {
          p.held_false.push_back(k);
        } else if (withhold(rng)) {
          p.held_true.push_back(k);
        } else {
          (void)p.tensor.AddIds(k, 1.0, 1.0);
        }
      }
    }
  }
  return p;
}

// AUC of the model's decisions: withheld true cells against false ones.
inline double HeldOutAuc(const Model& model, const Planted& p) {
  std::vector<CellKey> keys = p.held_true;
  keys.insert(keys.end(), p.held_false.begin(), p.held_false.end());
  std::vector<double> labels(p.held_true.size(), 1.0), d(keys.size());
  labels.resize(keys.size(), 0.0);
  model.Decide(keys, d);
  return RocAuc(labels, d);
}

// Where the tests find the copied data sets.
inline std::string DataDir(const std::string& name) {
  return std::string(ROAR_TEST_DATA) + "/" + name;
}

// The paper's Table II, as the salad scenario ships it.
inline std::string Table2Csv() {
  return std::string(ROAR_TEST_DATA) + "/../../robot/scenarios/salad/roar-table2.csv";
}

}  // namespace roar::learners::testing

namespace roar::learners::testing {

// Every bad input is a clear status, never a crash.
inline void ExpectBadInputStatuses(const Learner& learner) {
  FitOptions options;
  RelationTensor empty;
  EXPECT_EQ(learner.Fit(empty, options).status().code(), absl::StatusCode::kInvalidArgument);
  RelationTensor single;
  ASSERT_TRUE(single.Add("knife", "cut", "with").ok());
  ASSERT_TRUE(single.Add("knife", "stir", "with").ok());
  EXPECT_EQ(learner.Fit(single, options).status().code(), absl::StatusCode::kInvalidArgument);
  RelationTensor equal;
  ASSERT_TRUE(equal.Add("knife", "cut", "with").ok());
  ASSERT_TRUE(equal.Add("cleaver", "cut", "with").ok());
  auto all_equal = learner.Fit(equal, options);
  EXPECT_EQ(all_equal.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(all_equal.status().message().find("nothing to rank"), std::string::npos)
      << all_equal.status();
  FitOptions bad = options;
  bad.params["no_such_parameter"] = "1";
  EXPECT_EQ(learner.Fit(MakePlanted().tensor, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  // A stop requested before or during the fit ends it with CANCELLED.
  std::stop_source stop;
  stop.request_stop();
  FitOptions stopped = options;
  stopped.stop = stop.get_token();
  EXPECT_EQ(learner.Fit(MakePlanted().tensor, stopped).status().code(),
            absl::StatusCode::kCancelled);
  std::stop_source later;
  FitOptions midway = options;
  midway.stop = later.get_token();
  midway.progress = [&](double fraction, std::string_view) {
    if (fraction > 0.05) later.request_stop();
  };
  EXPECT_EQ(learner.Fit(MakePlanted().tensor, midway).status().code(),
            absl::StatusCode::kCancelled);
}

// A model saved to bytes and loaded back decides exactly as before.
inline void ExpectRoundTrip(const Model& model, const Planted& p) {
  auto loaded = LoadModel(model.Serialize());
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ((*loaded)->learner(), model.learner());
  std::vector<double> a(p.held_false.size()), b(p.held_false.size());
  model.Decide(p.held_false, a);
  (*loaded)->Decide(p.held_false, b);
  EXPECT_EQ(a, b);
  EXPECT_EQ((*loaded)->vocabulary().objects, model.vocabulary().objects);
  EXPECT_TRUE((*loaded)->IsKnown(p.tensor.cells()[0].key));
}

}  // namespace roar::learners::testing
