// Tests of the relation tensor.
#include "roar/learners/tensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace roar::learners {
namespace {

TEST(RelationTensor, AddsCellsAndMergesRepeatedEvidence) {
  RelationTensor t;
  ASSERT_TRUE(t.Add("knife", "cut", "with", 1.0, 1.0).ok());
  ASSERT_TRUE(t.Add("knife", "cut", "with", 0.0, 3.0).ok());
  ASSERT_TRUE(t.Add("cucumber", "cut", "null").ok());
  ASSERT_EQ(t.cells().size(), 2u);
  const Cell* c =
      t.Find({t.objects().Find("knife"), t.actions().Find("cut"), t.roles().Find("with")});
  ASSERT_NE(c, nullptr);
  EXPECT_DOUBLE_EQ(c->score, 0.25);  // weighted mean
  EXPECT_DOUBLE_EQ(c->weight, 4.0);
  EXPECT_EQ(t.objects().size(), 2);
  EXPECT_EQ(t.roles().size(), 2);
}

TEST(RelationTensor, GraphsShareOneEntityDictionary) {
  RelationTensor t(TensorKind::kGraph);
  ASSERT_TRUE(t.Add("mug.o", "ObjInRoom", "kitchen.r").ok());
  ASSERT_TRUE(t.Add("kitchen.r", "Near", "mug.o").ok());
  EXPECT_EQ(t.objects().size(), 2);
  EXPECT_EQ(&t.objects(), &t.roles());
  EXPECT_EQ(t.cells()[1].key.role, t.cells()[0].key.object);
}

TEST(RelationTensor, RejectsBadValuesWithAClearStatus) {
  RelationTensor t;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(t.Add("a", "b", "c", nan).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.Add("a", "b", "c", inf).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.Add("a", "b", "c", 1.5).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.Add("a", "b", "c", 1.0, 0.0).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.Add("a", "b", "c", 1.0, inf).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.Add("", "b", "c").code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.SetFeature("a", "heavy", nan).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(t.AddIds({5, 0, 0}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(t.cells().empty());
}

TEST(RelationTensor, KeepsOneValuePerFeature) {
  RelationTensor t;
  ASSERT_TRUE(t.SetFeature("banana", "edible", 0.5).ok());
  ASSERT_TRUE(t.SetFeature("banana", "edible", 1.0).ok());
  ASSERT_TRUE(t.SetFeature("banana", "long", 1.0).ok());
  const auto& f = t.FeaturesOf(t.objects().Find("banana"));
  ASSERT_EQ(f.size(), 2u);
  EXPECT_DOUBLE_EQ(f[0].second, 1.0);
  EXPECT_TRUE(t.cells().empty());  // features alone add no cell
  EXPECT_TRUE(t.FeaturesOf(99).empty());
}

}  // namespace
}  // namespace roar::learners
