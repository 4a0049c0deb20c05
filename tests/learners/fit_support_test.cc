// Tests of the learners' shared helpers.
#include "fit_support.h"

#include <gtest/gtest.h>

namespace roar::learners::internal {
namespace {

TEST(ParamReader, ParsesKnownAndReportsUnknownOrBadParameters) {
  Params p{{"rank", "8"}, {"mu", "0.5"}};
  ParamReader r(p);
  EXPECT_EQ(r.Int("rank", 4, 1, 100), 8);
  EXPECT_DOUBLE_EQ(r.Double("mu", 0.1, 0, 1), 0.5);
  EXPECT_EQ(r.Choice("loss", "hinge", {"hinge", "squared"}), "hinge");
  EXPECT_TRUE(r.Finish().ok());
  EXPECT_EQ(r.used().at("loss"), "hinge");

  Params bad{{"rank", "8x"}};
  ParamReader rb(bad);
  rb.Int("rank", 4, 1, 100);
  EXPECT_EQ(rb.Finish().code(), absl::StatusCode::kInvalidArgument);

  Params unknown{{"bogus", "1"}};
  ParamReader ru(unknown);
  ru.Int("rank", 4, 1, 100);
  const absl::Status s = ru.Finish();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("unknown parameter 'bogus'"), std::string::npos) << s;

  Params range{{"mu", "2"}};
  ParamReader rr(range);
  rr.Double("mu", 0.1, 0, 1);
  EXPECT_EQ(rr.Finish().code(), absl::StatusCode::kInvalidArgument);
}

TEST(FitCalibration, MapsLargerDecisionsToLargerScores) {
  std::vector<double> d, labels, w;
  for (int i = 0; i < 100; ++i) {
    d.push_back(i / 10.0);
    labels.push_back(i >= 60 ? 1.0 : (i % 5 == 0 ? 1.0 : 0.0));
    w.push_back(1.0);
  }
  auto [scale, offset] = FitCalibration(d, labels, w);
  EXPECT_GT(scale, 0.0);
  const double at_low = 1 / (1 + std::exp(-(scale * 1.0 + offset)));
  const double at_high = 1 / (1 + std::exp(-(scale * 9.0 + offset)));
  EXPECT_LT(at_low, 0.5);
  EXPECT_GT(at_high, 0.5);
}

TEST(CheckTrainable, NamesWhatIsMissing) {
  RelationTensor empty;
  EXPECT_NE(CheckTrainable(empty).message().find("empty"), std::string::npos);
  RelationTensor single;
  ASSERT_TRUE(single.Add("knife", "cut", "with").ok());
  ASSERT_TRUE(single.Add("knife", "stir", "with").ok());
  EXPECT_NE(CheckTrainable(single).message().find("single object"), std::string::npos);
  RelationTensor negatives;
  ASSERT_TRUE(negatives.Add("a", "cut", "with", 0.0).ok());
  ASSERT_TRUE(negatives.Add("b", "cut", "with", 0.0).ok());
  EXPECT_EQ(CheckTrainable(negatives).code(), absl::StatusCode::kInvalidArgument);
  // All scores equal and every cell known: nothing left to rank.
  RelationTensor full;
  ASSERT_TRUE(full.Add("a", "cut", "with").ok());
  ASSERT_TRUE(full.Add("b", "cut", "with").ok());
  EXPECT_NE(CheckTrainable(full).message().find("nothing to rank"), std::string::npos);
  // All scores equal but unobserved cells exist: closed-world training works.
  ASSERT_TRUE(full.Add("a", "stir", "with").ok());
  EXPECT_TRUE(CheckTrainable(full).ok());
}

TEST(ByteReader, RejectsTruncatedInput) {
  std::string bytes;
  ByteWriter w(&bytes);
  w.Str("hello");
  w.Doubles(std::vector<double>{1, 2, 3});
  ByteReader r(std::string_view(bytes).substr(0, bytes.size() - 4));
  EXPECT_EQ(r.Str(), "hello");
  r.Doubles();
  EXPECT_FALSE(r.ok());
}

}  // namespace
}  // namespace roar::learners::internal
