// Tests of SECs: parsing rows, matching with don't-cares, extraction from contact graphs and
// similarity.
#include "roar/exec/sec.h"

#include "roar_testing_core.h"

namespace roar::exec {
namespace {

Sec FromRows(std::array<std::string, kPairCount> rows) {
  auto sec = Sec::FromRows(rows);
  EXPECT_TRUE(sec.ok()) << sec.status();
  return sec.ok() ? *sec : Sec();
}

// pick and place as in the paper's Fig. 4.
Sec PickPlace() { return FromRows({"NTTTN", "NNNNN", "NNNNN", "NNNTT", "TTNNN", "TTTTT"}); }

Relations Column(const std::string& s) {
  Relations r{};
  for (int k = 0; k < kPairCount; ++k) r[k] = *ParseRelation(s[k]);
  return r;
}

TEST(Sec, ParsesRowsAndPrintsThem) {
  Sec sec = PickPlace();
  EXPECT_EQ(sec.columns(), 5);
  EXPECT_EQ(sec.at(0, 1), Relation::kTouching);
  EXPECT_EQ(sec.RowString(4), "TTNNN");
  EXPECT_EQ(RelationsString(sec.column(3)), "TNNTNT");
  EXPECT_NE(sec.ToString().find("primary-support          T T N N N"), std::string::npos)
      << sec.ToString();
  EXPECT_EQ(RowName(4), "primary-support");
  EXPECT_EQ(*ParseRowName("secondary-support"), 5);
  EXPECT_EQ(*ParseRole("support"), Role::kSupport);
}

TEST(Sec, RejectsMalformedRows) {
  auto bad = Sec::FromRows({"NTX", "NNN", "NNN", "NNN", "NNN", "NNN"});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("manipulator-primary, column 3"), std::string::npos)
      << bad.status();
  auto ragged = Sec::FromRows({"NT", "NNN", "NN", "NN", "NN", "NN"});
  ASSERT_FALSE(ragged.ok());
  EXPECT_NE(ragged.status().message().find("manipulator-secondary has 3 columns"),
            std::string::npos)
      << ragged.status();
  EXPECT_FALSE(ParseRowName("hand-cup").ok());
  EXPECT_FALSE(ParseRelation('x').ok());
}

TEST(Sec, DontCareAndAbsentEntries) {
  Relations expected = Column("TN*NTA");
  EXPECT_TRUE(RelationsMatch(expected, Column("TNTNTA")));
  EXPECT_TRUE(RelationsMatch(expected, Column("TNNNTA")));
  EXPECT_FALSE(RelationsMatch(expected, Column("TNNNTN")));
  EXPECT_EQ(MismatchedRows(expected, Column("NNNNNA")), (std::vector<int>{0, 4}));
}

TEST(Sec, ExtractionKeepsOnlyTheColumnsWhereARelationChanges) {
  std::vector<ContactGraph> graphs;
  auto add = [&](double t, const char* c) { graphs.push_back({t, Column(c)}); };
  add(0.0, "NNNNTT");
  add(0.1, "NNNNTT");
  add(0.2, "TNNNTT");
  add(0.3, "TNNNTT");
  add(0.4, "TNNNNT");
  add(0.5, "TNNTNT");
  add(0.6, "TNNTNT");
  add(0.7, "NNNTNT");
  Sec sec = ExtractSec(graphs);
  EXPECT_EQ(sec, PickPlace());
  EXPECT_EQ(ExtractSec({}).columns(), 0);
}

TEST(Sec, ExtractionIgnoresChatterShorterThanTheMinimum) {
  std::vector<ContactGraph> graphs;
  auto add = [&](double t, const char* c) { graphs.push_back({t, Column(c)}); };
  add(0.00, "NNNNTT");
  add(0.01, "NNNNNT");  // a 10 ms bounce
  add(0.02, "NNNNTT");
  add(0.10, "TNNNTT");
  add(0.20, "TNNNTT");
  EXPECT_EQ(ExtractSec(graphs, 0.0).columns(), 4);
  Sec filtered = ExtractSec(graphs, 0.03);
  ASSERT_EQ(filtered.columns(), 2);
  EXPECT_EQ(RelationsString(filtered.column(1)), "TNNNTT");
}

TEST(Sec, SimilarityIsOneForTheSameSecAndInvariantToRoleNames) {
  Sec a = PickPlace();
  SecSimilarity same = CompareSecs(a, a);
  EXPECT_DOUBLE_EQ(same.spatial, 1.0);
  EXPECT_DOUBLE_EQ(same.temporal, 1.0);
  EXPECT_DOUBLE_EQ(same.total, 1.0);
  // The same chain with secondary and support swapped: an observer cannot tell them apart.
  Sec swapped = FromRows({"NTTTN", "NNNNN", "NNNNN", "TTNNN", "NNNTT", "TTTTT"});
  EXPECT_DOUBLE_EQ(CompareSecs(a, swapped).total, 1.0);
}

TEST(Sec, SimilarityRanksRelatedChainsAboveUnrelatedOnes) {
  Sec pick = PickPlace();
  // The same with an extra chatter column in the middle.
  Sec noisy = FromRows({"NTTTTN", "NNNNNN", "NNNNNN", "NNNNTT", "TTNTNN", "TTTTTT"});
  // A push: the hand touches the object, which never leaves its support.
  Sec push = FromRows({"NTN", "NNN", "NNN", "AAA", "TTT", "AAA"});
  double related = CompareSecs(noisy, pick).total;
  double unrelated = CompareSecs(push, pick).total;
  EXPECT_GT(related, 0.75);
  EXPECT_LT(unrelated, 0.6);
  EXPECT_GT(related, unrelated);
  EXPECT_DOUBLE_EQ(CompareSecs(noisy, pick).total, CompareSecs(pick, noisy).total);
}

}  // namespace
}  // namespace roar::exec
