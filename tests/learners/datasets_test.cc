// Tests of the published data set loaders.
#include "roar/learners/datasets.h"

#include <gtest/gtest.h>

#include <set>

#include "planted.h"
#include "roar_testing_core.h"

namespace roar::learners {
namespace {

TEST(Forbes, LoadsTheSituatedSplitPerObject) {
  auto f = LoadForbesSituated(testing::DataDir("forbes-physical-commonsense"));
  ROAR_ASSERT_OK(f);
  EXPECT_EQ(f->train_objects.size(), 64u);
  EXPECT_EQ(f->test_objects.size(), 16u);
  std::set<std::string> test_objects(f->test_objects.begin(), f->test_objects.end());
  for (const NamedCell& c : f->train) {
    EXPECT_FALSE(test_objects.contains(c.object)) << c.object;
    EXPECT_GE(c.score, 0.0);
    EXPECT_LE(c.score, 1.0);
  }
  size_t positives = 0;
  for (const NamedCell& c : f->test) {
    EXPECT_TRUE(test_objects.contains(c.object)) << c.object;
    EXPECT_TRUE(c.score == 0.0 || c.score == 1.0);
    positives += c.score == 1.0;
  }
  EXPECT_GT(positives, 100u);
  EXPECT_GT(f->test.size() - positives, 100u);
  // 50 properties for each of the 80 objects.
  EXPECT_EQ(f->features.size(), 80u * 50u);
}

TEST(Forbes, AMissingDirectoryIsNotFound) {
  EXPECT_EQ(LoadForbesSituated("/nonexistent").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace roar::learners
