// The read model: snapshots derived incrementally equal those built at once,
// and untouched parts are shared, not copied.
#include "read/read_model.h"

#include <algorithm>
#include <random>
#include <thread>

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
  s.ForEachPosted(static_cast<size_t>(c), [&](const ObjectEntry* e) { out.push_back(e->name); });
  EXPECT_EQ(out.size(), s.postings[c]->size);
  std::sort(out.begin(), out.end());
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

// A model streamed in one object at a time is the model given at once,
// including an object the model alone knows.
TEST(ReadModel, AModelStreamedPerObjectEqualsTheModelGivenAtOnce) {
  SnapshotBuilder b0(std::make_shared<Snapshot>());
  b0.SetFacts("knife", {{"cut", "with", B(1)}});
  b0.SetFacts("spoon", {{"stir", "with", B(1)}});
  b0.SetModel(1, {{"spoon", "cut", "with", 0.2, 0.5}});
  auto base = b0.Build(1);
  const std::vector<CellPrediction> all = {{"knife", "stir", "with", 0.4, 0.6},
                                           {"knife", "cut", "null", 0.7, 0.3},
                                           {"ladle", "stir", "with", 0.9, 0.8}};
  SnapshotBuilder at_once(base);
  at_once.SetModel(2, all);
  auto a = at_once.Build(2);
  SnapshotBuilder streamed(base);
  streamed.SetModel(2, {});
  streamed.AddModelPredictions("knife", {all[0], all[1]});
  streamed.AddModelPredictions("ladle", {all[2]});
  auto s = streamed.Build(2);
  EXPECT_EQ(s->model_version, 2);
  EXPECT_EQ(s->size(), a->size());
  for (const char* name : {"knife", "spoon", "ladle"}) {
    const ObjectEntry* x = a->Find(name);
    const ObjectEntry* y = s->Find(name);
    ASSERT_NE(x, nullptr) << name;
    ASSERT_NE(y, nullptr) << name;
    ASSERT_EQ(x->inferred.size(), y->inferred.size()) << name;
    for (size_t i = 0; i < x->inferred.size(); ++i) {
      EXPECT_EQ(x->inferred[i].column, y->inferred[i].column) << name;
      EXPECT_EQ(x->inferred[i].score, y->inferred[i].score) << name;
      EXPECT_EQ(x->inferred[i].confidence, y->inferred[i].confidence) << name;
    }
  }
  EXPECT_TRUE(s->Find("spoon")->inferred.empty()) << "the old model's prediction went with it";
  EXPECT_EQ(Posted(*s, "stir", "with"), Posted(*a, "stir", "with"));
  EXPECT_EQ(Posted(*s, "stir", "with"), (std::vector<std::string>{"knife", "ladle", "spoon"}));
}

TEST(ReadModel, AChangeSharesWhatItDoesNotTouch) {
  SnapshotBuilder b0(std::make_shared<Snapshot>());
  b0.SetFacts("knife", {{"cut", "with", B(1)}});
  b0.SetFacts("spoon", {{"stir", "with", B(1)}});
  auto s0 = b0.Build(1);
  SnapshotBuilder b1(s0);
  b1.SetFacts("knife", {{"cut", "with", B(1)}, {"stir", "with", B(1)}});
  auto s1 = b1.Build(2);
  EXPECT_EQ(s1->Find("spoon"), s0->Find("spoon")) << "untouched objects are shared";
  EXPECT_NE(s1->Find("knife"), s0->Find("knife"));
  EXPECT_EQ(s0->Find("knife")->facts.size(), 1u) << "the old snapshot is unchanged";
  EXPECT_EQ(Posted(*s1, "stir", "with"), (std::vector<std::string>{"knife", "spoon"}));
  EXPECT_EQ(Posted(*s0, "stir", "with"), (std::vector<std::string>{"spoon"}));
  // New evidence in a cell the object already has changes no posting list.
  SnapshotBuilder b2(s1);
  b2.SetFacts("knife", {{"cut", "with", B(0.2)}, {"stir", "with", B(1)}});
  auto s2 = b2.Build(3);
  const auto cut = static_cast<size_t>(s2->columns->Find("cut", "with"));
  EXPECT_EQ(s2->postings[cut], s1->postings[cut]);
  EXPECT_DOUBLE_EQ(s2->Find("knife")->FindFact(static_cast<ColumnId>(cut))->belief.score, 0.2);
  EXPECT_EQ(s2->Find("knife")->id, s1->Find("knife")->id) << "ids are stable";
}

// Setting some cells of an object (what new evidence of those cells loads)
// replaces those cells only: the object's other facts stay, a named cell
// without a fact goes, and the old snapshot is unchanged.
TEST(ReadModel, SettingSomeCellsKeepsTheObjectsOtherFacts) {
  SnapshotBuilder b0(std::make_shared<Snapshot>());
  b0.SetFacts("knife", {{"cut", "with", B(1)}, {"stir", "with", B(0.8)}, {"cut", "null", B(0.3)}});
  auto s0 = b0.Build(1);
  SnapshotBuilder b1(s0);
  // "stir with" changes, "peel with" is new, "cut null" lost its evidence;
  // a fact given for a cell not named is ignored.
  b1.SetCells("knife", {{"stir", "with"}, {"peel", "with"}, {"cut", "null"}, {"dice", "with"}},
              {{"peel", "with", B(0.6)}, {"stir", "with", B(0.1)}, {"cut", "with", B(0)}});
  b1.SetCells("spoon", {{"stir", "with"}}, {{"stir", "with", B(0.9)}});
  auto s1 = b1.Build(2);
  const ObjectEntry* knife = s1->Find("knife");
  ASSERT_NE(knife, nullptr);
  auto score = [&](const Snapshot& s, const ObjectEntry* e, const char* action, const char* role) {
    const int64_t c = s.columns->Find(action, role);
    const Fact* f = c < 0 ? nullptr : e->FindFact(static_cast<ColumnId>(c));
    return f == nullptr ? -1.0 : f->belief.score;
  };
  EXPECT_EQ(knife->facts.size(), 3u);
  EXPECT_DOUBLE_EQ(score(*s1, knife, "cut", "with"), 1) << "untouched";
  EXPECT_DOUBLE_EQ(score(*s1, knife, "stir", "with"), 0.1);
  EXPECT_DOUBLE_EQ(score(*s1, knife, "peel", "with"), 0.6);
  EXPECT_DOUBLE_EQ(score(*s1, knife, "cut", "null"), -1) << "gone";
  EXPECT_TRUE(std::is_sorted(knife->facts.begin(), knife->facts.end(),
                             [](const Fact& a, const Fact& b) { return a.column < b.column; }));
  EXPECT_EQ(Posted(*s1, "cut", "null"), std::vector<std::string>{});
  EXPECT_LT(s1->columns->Find("dice", "with"), 0) << "a cell without evidence adds no column";
  EXPECT_EQ(Posted(*s1, "peel", "with"), (std::vector<std::string>{"knife"}));
  EXPECT_EQ(Posted(*s1, "stir", "with"), (std::vector<std::string>{"knife", "spoon"}))
      << "an object new to the snapshot is created";
  EXPECT_DOUBLE_EQ(score(*s0, s0->Find("knife"), "stir", "with"), 0.8) << "the old view holds";
  EXPECT_EQ(s0->Find("knife")->facts.size(), 3u);
  EXPECT_EQ(Posted(*s0, "cut", "null"), (std::vector<std::string>{"knife"}));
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
    // Now and then an object goes, or gets predictions of its own.
    if (rng() % 3 == 0) {
      std::string obj = "o" + std::to_string(rng() % 15);
      truth.erase(obj);
      b.RemoveObject(obj);
    }
    snap = b.Build(round + 1);
  }
  SnapshotBuilder full(std::make_shared<Snapshot>());
  for (auto& [obj, facts] : truth) full.SetFacts(obj, facts);
  auto expect = full.Build(0);
  ASSERT_EQ(snap->size(), expect->size());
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

// Everything a reader can see of a snapshot, as text.
std::string Dump(const Snapshot& s) {
  std::vector<std::string> lines;
  s.ForEachObject([&](const ObjectEntry& e) {
    std::string line = e.name + ":";
    for (const auto& f : e.facts) line += " " + std::to_string(f.column) + "=" + std::to_string(f.belief.score);
    for (const auto& f : e.inferred) line += " ~" + std::to_string(f.column) + "=" + std::to_string(f.score);
    lines.push_back(line);
  });
  std::sort(lines.begin(), lines.end());
  std::string out = "revision " + std::to_string(s.revision) + " objects " + std::to_string(s.size()) + "\n";
  for (size_t c = 0; c < s.postings.size(); ++c) {
    out += "column " + std::to_string(c) + ":";
    if (s.postings[c]) {
      std::vector<std::string> names;
      s.ForEachPosted(c, [&](const ObjectEntry* e) { names.push_back(e->name); });
      std::sort(names.begin(), names.end());
      for (const auto& n : names) out += " " + n;
    }
    out += "\n";
  }
  for (const auto& l : lines) out += l + "\n";
  return out;
}

TEST(ReadModel, RemovedObjectsAreGoneAndPredictionsChangePerObject) {
  SnapshotBuilder b0(std::make_shared<Snapshot>());
  b0.SetFacts("knife", {{"cut", "with", B(1)}});
  b0.SetFacts("spoon", {{"stir", "with", B(1)}});
  b0.SetModel(2, {{"spoon", "cut", "with", 0.3, 0.9}});
  auto s0 = b0.Build(1);
  SnapshotBuilder b1(s0);
  b1.RemoveObject("knife");
  b1.SetPredictions("spoon", {{"spoon", "pour", "from", 0.7, 0.6}});
  auto s1 = b1.Build(2);
  EXPECT_EQ(s1->Find("knife"), nullptr);
  EXPECT_EQ(s1->size(), 1u);
  EXPECT_EQ(Posted(*s1, "cut", "with"), std::vector<std::string>{})
      << "neither the removed knife's fact nor spoon's old prediction";
  EXPECT_EQ(Posted(*s1, "pour", "from"), std::vector<std::string>{"spoon"});
  EXPECT_EQ(s1->model_version, 2);
  ASSERT_NE(s0->Find("knife"), nullptr) << "the old snapshot is unchanged";
  EXPECT_EQ(Posted(*s0, "cut", "with"), (std::vector<std::string>{"knife", "spoon"}));
  // Removing an unknown object is nothing.
  SnapshotBuilder b2(s1);
  b2.RemoveObject("unicorn");
  EXPECT_EQ(b2.Build(3)->size(), 1u);
}

TEST(ReadModel, RenamingAPredicateRefreshesOnlyTheObjectsInItsColumn) {
  SnapshotBuilder b0(std::make_shared<Snapshot>());
  b0.SetFacts("knife", {{"cut", "with", B(1)}});
  b0.SetFacts("spoon", {{"stir", "with", B(1)}});
  b0.SetPredicates({{"cut", "with", "cutWith"}, {"stir", "with", "stirWith"}});
  auto s0 = b0.Build(1);
  SnapshotBuilder b1(s0);
  b1.SetPredicates({{"cut", "with", "sliceWith"}, {"stir", "with", "stirWith"}});
  auto s1 = b1.Build(2);
  EXPECT_NE(s1->Find("knife"), s0->Find("knife")) << "its reply names the predicate";
  EXPECT_EQ(s1->Find("spoon"), s0->Find("spoon"));
  EXPECT_GE(s1->columns->FindPredicate("sliceWith"), 0);
  EXPECT_LT(s1->columns->FindPredicate("cutWith"), 0);
}

// A reader holding a snapshot sees exactly the same while thousands of
// changes are applied on top of it (no torn reads: views are immutable).
TEST(ReadModel, AHeldViewIsUnchangedWhileChangesApply) {
  std::mt19937 rng(5);
  SnapshotBuilder b0(std::make_shared<Snapshot>());
  for (int i = 0; i < 2000; ++i)
    b0.SetFacts("o" + std::to_string(i), {{"cut", "with", B(0.5)}, {"stir", "null", B(0.25)}});
  std::shared_ptr<const Snapshot> held = b0.Build(1);
  const std::string before = Dump(*held);
  SnapshotHolder holder;
  holder.Set(held);
  std::atomic<bool> stop{false};
  std::atomic<int> checks{0};
  std::string mismatch;
  std::thread reader([&] {
    while (!stop) {
      if (Dump(*held) != before) {
        mismatch = "the held view changed";
        return;
      }
      auto now = holder.Get();  // a reader of the newest view never sees a torn one
      now->ForEachObject([&](const ObjectEntry& e) {
        if (e.fact_columns.size() != e.facts.size()) mismatch = "torn entry " + e.name;
      });
      ++checks;
    }
  });
  std::shared_ptr<const Snapshot> snap = held;
  for (int round = 0; round < 300; ++round) {
    SnapshotBuilder b(snap);
    for (int k = 0; k < 20; ++k) {
      std::string obj = "o" + std::to_string(rng() % 2500);
      if (rng() % 5 == 0) {
        b.RemoveObject(obj);
      } else {
        b.SetFacts(obj, {{"pour", "from", B((rng() % 100) / 100.0)}});
      }
    }
    snap = b.Build(static_cast<uint64_t>(round + 2));
    holder.Set(snap);
  }
  stop = true;
  reader.join();
  EXPECT_EQ(mismatch, "");
  EXPECT_EQ(Dump(*held), before);
  EXPECT_GT(checks.load(), 0);
}

// The full rebuild (the benchmark's baseline) gives the same snapshot.
TEST(ReadModel, TheFullRebuildEqualsTheIncrementalOne) {
  SnapshotBuilder b0(std::make_shared<Snapshot>());
  for (int i = 0; i < 300; ++i) b0.SetFacts("o" + std::to_string(i), {{"cut", "with", B(0.5)}});
  auto s0 = b0.Build(1);
  auto apply = [&](bool full) {
    SnapshotBuilder b(s0);
    b.set_full_rebuild(full);
    b.RemoveObject("o7");
    b.SetFacts("o8", {{"stir", "with", B(1)}});
    b.SetFacts("new", {{"cut", "with", B(1)}});
    return b.Build(2);
  };
  EXPECT_EQ(Dump(*apply(true)), Dump(*apply(false)));
}

}  // namespace
}  // namespace roar::server
