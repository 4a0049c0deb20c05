// The read model: snapshots derived incrementally equal those built at once,
// and untouched parts are shared, not copied.
#include "read_model.h"

#include <random>

#include "roar_testing.h"

namespace roar::server {
namespace {

Belief B(double score) {
  Belief b;
  b.score = score;
  b.confidence = 0.5;
  b.total_weight = 1;
  b.observation_count = 1;
  return b;
}

// Names of the objects in a column's postings, by (action, role).
std::vector<std::string> Posted(const Snapshot& s, const std::string& action,
                                const std::string& role) {
  std::vector<std::string> out;
  int64_t c = s.columns->Find(action, role);
  if (c < 0 || static_cast<size_t>(c) >= s.postings.size() || !s.postings[c]) return out;
  for (const ObjectEntry* e : *s.postings[c]) out.push_back(e->name);
  return out;
}

TEST(ReadModel, FactsPredicatesAndPredictions) {
  SnapshotBuilder b(std::make_shared<Snapshot>());
  b.SetFacts("knife", {{"cut", "with", B(1)}, {"stir", "with", B(0.8)}});
  b.SetFacts("spoon", {{"stir", "with", B(1)}});
  b.AddObject("bowl");
  b.SetPredicates(
      {{"cut", "with", "cutWith"}, {"stir", "with", "stirWith"}, {"cut", "null", "cutObj"}});
  b.SetModel(3, {{"spoon", "cut", "with", 0.3, 0.9}, {"knife", "cut", "with", 0.1, 0.9}});
  auto s = b.Build(5);
  EXPECT_EQ(s->revision, 5u);
  EXPECT_EQ(s->model_version, 3);
  ASSERT_NE(s->Find("bowl"), nullptr);
  EXPECT_EQ(s->Find("unicorn"), nullptr);
  int64_t cut_with = s->columns->FindPredicate("cutWith");
  ASSERT_GE(cut_with, 0);
  EXPECT_EQ(s->columns->predicate[cut_with], "cutWith");
  EXPECT_GE(s->columns->FindPredicate("cutObj"), 0)
      << "a predicate without facts still has a column";
  const ObjectEntry* spoon = s->Find("spoon");
  EXPECT_EQ(spoon->FindFact(static_cast<ColumnId>(cut_with)), nullptr);
  ASSERT_NE(spoon->FindInferred(static_cast<ColumnId>(cut_with)), nullptr);
  EXPECT_DOUBLE_EQ(spoon->FindInferred(static_cast<ColumnId>(cut_with))->score, 0.3);
  EXPECT_EQ(Posted(*s, "cut", "with"), (std::vector<std::string>{"knife", "spoon"}));
  EXPECT_EQ(Posted(*s, "stir", "with"), (std::vector<std::string>{"knife", "spoon"}));
}

TEST(ReadModel, AChangeSharesWhatItDoesNotTouch) {
  SnapshotBuilder b0(std::make_shared<Snapshot>());
  b0.SetFacts("knife", {{"cut", "with", B(1)}});
  b0.SetFacts("spoon", {{"stir", "with", B(1)}});
  auto s0 = b0.Build(1);
  SnapshotBuilder b1(s0);
  b1.SetFacts("knife", {{"cut", "with", B(1)}, {"stir", "with", B(1)}});
  auto s1 = b1.Build(2);
  EXPECT_EQ(s1->objects.at("spoon"), s0->objects.at("spoon")) << "untouched objects are shared";
  EXPECT_NE(s1->objects.at("knife"), s0->objects.at("knife"));
  EXPECT_EQ(s0->Find("knife")->facts.size(), 1u) << "the old snapshot is unchanged";
  EXPECT_EQ(Posted(*s1, "stir", "with"), (std::vector<std::string>{"knife", "spoon"}));
  EXPECT_EQ(Posted(*s0, "stir", "with"), (std::vector<std::string>{"spoon"}));
}

// Random edits applied one snapshot at a time give the same postings and
// facts as building the final state at once.
TEST(ReadModel, IncrementalUpdatesEqualAFullBuild) {
  std::mt19937 rng(11);
  std::map<std::string, std::vector<CellFact>> truth;
  auto snap = std::make_shared<const Snapshot>();
  const char* actions[] = {"cut", "stir", "drop", "pour"};
  const char* roles[] = {"null", "with", "from"};
  for (int round = 0; round < 60; ++round) {
    SnapshotBuilder b(snap);
    for (int k = 0; k < 1 + static_cast<int>(rng() % 4); ++k) {
      std::string obj = "o" + std::to_string(rng() % 15);
      std::vector<CellFact> facts;
      std::set<std::pair<int, int>> used;
      for (int f = 0; f < static_cast<int>(rng() % 4); ++f) {
        int a = rng() % 4, r = rng() % 3;
        if (!used.insert({a, r}).second) continue;
        facts.push_back({actions[a], roles[r], B((rng() % 100) / 100.0)});
      }
      truth[obj] = facts;
      b.SetFacts(obj, facts);
    }
    snap = b.Build(round + 1);
  }
  SnapshotBuilder full(std::make_shared<Snapshot>());
  for (auto& [obj, facts] : truth) full.SetFacts(obj, facts);
  auto expect = full.Build(0);
  ASSERT_EQ(snap->objects.size(), expect->objects.size());
  for (const char* a : actions) {
    for (const char* r : roles) {
      EXPECT_EQ(Posted(*snap, a, r), Posted(*expect, a, r)) << a << "/" << r;
    }
  }
  for (const auto& [obj, facts] : truth) {
    const ObjectEntry* e = snap->Find(obj);
    ASSERT_NE(e, nullptr);
    ASSERT_EQ(e->facts.size(), facts.size());
    for (const auto& f : facts) {
      const Fact* got = e->FindFact(static_cast<ColumnId>(snap->columns->Find(f.action, f.role)));
      ASSERT_NE(got, nullptr);
      EXPECT_DOUBLE_EQ(got->belief.score, f.belief.score);
    }
  }
}

}  // namespace
}  // namespace roar::server
