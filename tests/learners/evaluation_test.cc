// Tests of reading relation CSVs, the evaluation protocols and baselines,
// and the learners measured on real robot knowledge (RoboCSE THOR_U, Forbes
// et al.'s situated physical commonsense) against fixed floors.
#include "roar/learners/evaluation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "planted.h"
#include "roar/learners/datasets.h"
#include "roar_testing_core.h"

namespace roar::learners {
namespace {

TEST(CellsCsv, ReadsGraphAndAffordanceFiles) {
  auto g = ParseCellsCsv("head,relation,tail\nmug.o,ObjInRoom,kitchen.r\n", "g.csv");
  ROAR_ASSERT_OK(g);
  EXPECT_EQ(g->kind, TensorKind::kGraph);
  ASSERT_EQ(g->cells.size(), 1u);
  EXPECT_EQ(g->cells[0].role, "kitchen.r");
  EXPECT_DOUBLE_EQ(g->cells[0].score, 1.0);
  // The paper's Table II layout: the predicate column is ignored.
  auto t = ReadCellsCsv(testing::Table2Csv());
  ROAR_ASSERT_OK(t);
  EXPECT_EQ(t->kind, TensorKind::kAffordance);
  EXPECT_EQ(t->cells.size(), 16u);
  EXPECT_EQ(t->cells[3].object, "knife");
  EXPECT_EQ(t->cells[3].role, "with");
  auto w = ParseCellsCsv("object,action,role,score,weight\nknife,cut,with,0.25,2\n", "w.csv");
  ROAR_ASSERT_OK(w);
  EXPECT_DOUBLE_EQ(w->cells[0].score, 0.25);
  EXPECT_DOUBLE_EQ(w->cells[0].weight, 2.0);
}

TEST(CellsCsv, ErrorsNameFileLineAndWhatWasExpected) {
  auto expect = [](const std::string& text, const std::string& message) {
    auto r = ParseCellsCsv(text, "bad.csv");
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find(message), std::string::npos) << r.status();
  };
  expect("a,b,c\n", "bad.csv:1:1: expected a header");
  expect("object,action,role,score\nknife,cut,with,high\n",
         "bad.csv:2:4: score: expected a number");
  expect("object,action,role,score\nknife,cut,with,nan\n",
         "bad.csv:2:4: score: 'nan' is not finite");
  expect("object,action,role,score\nknife,cut,with,1.5\n", "not in [0, 1]");
  expect("object,action,role\nknife,cut\n", "bad.csv:2:1: expected 3 fields");
  expect("object,action,role,weight\nknife,cut,with,0\n", "weight must be positive");
  EXPECT_EQ(ReadCellsCsv("/nonexistent.csv").status().code(), absl::StatusCode::kNotFound);
}

TEST(LinkPrediction, FiltersOtherTrueCellsAndAveragesTies) {
  Vocabulary v{TensorKind::kAffordance, {"o0", "o1", "o2"}, {"a"}, {"r0", "r1", "r2", "r3"}};
  // Score = role id for tails, object id for heads: (o1, a, r1) ranks 3rd of 4
  // roles, 2nd of 3 objects; filtering (o1, a, r3) lifts it to 2nd.
  Scorer scorer = [](std::span<const CellKey> cells, std::span<double> out) {
    for (size_t i = 0; i < cells.size(); ++i) out[i] = cells[i].role + cells[i].object;
  };
  const std::vector<CellKey> test = {{1, 0, 1}};
  auto plain = EvaluateLinks(scorer, v, test, {});
  EXPECT_DOUBLE_EQ(plain.tail_ranks[0], 3.0);
  EXPECT_DOUBLE_EQ(plain.head_ranks[0], 2.0);
  auto filtered = EvaluateLinks(scorer, v, test, {PackKey({1, 0, 3})});
  EXPECT_DOUBLE_EQ(filtered.tail_ranks[0], 2.0);
  Scorer flat = [](std::span<const CellKey>, std::span<double> out) {
    std::fill(out.begin(), out.end(), 0.0);
  };
  EXPECT_DOUBLE_EQ(EvaluateLinks(flat, v, test, {}).tail_ranks[0], 2.5);  // mean of 1..4
}

// THOR_U with the official split and the RoboCSE protocol.
struct Thor {
  CellTable train, valid, test, gt;
  RelationTensor tensor{TensorKind::kGraph};
  Vocabulary vocab;
  std::vector<CellKey> test_keys;
  std::unordered_set<uint64_t> filter;
};

const Thor& LoadThor() {
  static const Thor* thor = [] {
    auto* t = new Thor;
    const std::string dir = testing::DataDir("robocse-thor-u");
    t->train = ReadCellsCsv(dir + "/train.csv").value();
    t->valid = ReadCellsCsv(dir + "/valid.csv").value();
    t->test = ReadCellsCsv(dir + "/test.csv").value();
    t->gt = ReadCellsCsv(dir + "/gt.csv").value();
    std::vector<NamedCell> extra = t->valid.cells;
    extra.insert(extra.end(), t->test.cells.begin(), t->test.cells.end());
    extra.insert(extra.end(), t->gt.cells.begin(), t->gt.cells.end());
    t->tensor = BuildTensor(TensorKind::kGraph, t->train.cells, {}, extra).value();
    t->vocab = Vocabulary{TensorKind::kGraph, t->tensor.objects().names(),
                          t->tensor.actions().names(), t->tensor.roles().names()};
    t->test_keys = ToKeys(t->vocab, t->test.cells).value();
    for (const auto* table : {&t->train, &t->valid, &t->test, &t->gt}) {
      const std::vector<CellKey> keys = ToKeys(t->vocab, table->cells).value();
      for (const CellKey& k : keys) t->filter.insert(PackKey(k));
    }
    return t;
  }();
  return *thor;
}

class ThorU : public ::testing::TestWithParam<const char*> {};

TEST_P(ThorU, BeatsPerRelationPopularityByAWideMargin) {
  const Thor& thor = LoadThor();
  const double popularity =
      EvaluateLinks(PopularityBaseline(thor.tensor), thor.vocab, thor.test_keys, thor.filter)
          .both.mrr;
  EXPECT_NEAR(popularity, 0.42, 0.02);  // the published per-relation popularity
  FitOptions options;
  options.threads = 2;
  auto sel = SelectAndFit(*MakeLearner(GetParam()).value(), thor.tensor, thor.valid.cells, options);
  ROAR_ASSERT_OK(sel);
  EXPECT_EQ(sel->metric.name, "mrr");
  const LinkReport r =
      EvaluateLinks(ScorerOf(*sel->model), thor.vocab, thor.test_keys, thor.filter);
  EXPECT_GE(r.both.mrr, popularity + 0.15) << GetParam();
  EXPECT_GT(r.both.hits10, 0.75) << GetParam();
  EXPECT_LE(r.mrr.low, r.both.mrr);
  EXPECT_GE(r.mrr.high, r.both.mrr);
}

TEST_P(ThorU, FinalFitOnTrainAndValidKeepsTheMarginOverPopularityOnTheSameCells) {
  // Parameters chosen on valid, the chosen model refitted on train + valid;
  // the baseline counts the same cells.
  const Thor& thor = LoadThor();
  auto both = WithCells(thor.tensor, thor.valid.cells);
  ROAR_ASSERT_OK(both);
  EXPECT_EQ(both->cells().size(), thor.train.cells.size() + thor.valid.cells.size());
  const double popularity =
      EvaluateLinks(PopularityBaseline(*both), thor.vocab, thor.test_keys, thor.filter).both.mrr;
  FitOptions options;
  options.threads = 2;
  auto sel = SelectAndFit(*MakeLearner(GetParam()).value(), thor.tensor, thor.valid.cells, options,
                          /*group_by_object=*/false, /*folds=*/3, &*both);
  ROAR_ASSERT_OK(sel);
  // The final model knows the validation cells as training cells.
  const auto& known = sel->model->common().known;
  const std::vector<CellKey> valid_keys = ToKeys(thor.vocab, thor.valid.cells).value();
  for (const CellKey& k : valid_keys) {
    ASSERT_TRUE(std::binary_search(known.begin(), known.end(), PackKey(k)));
  }
  const LinkReport r =
      EvaluateLinks(ScorerOf(*sel->model), thor.vocab, thor.test_keys, thor.filter);
  EXPECT_GE(r.both.mrr, popularity + 0.15) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(Learners, ThorU, ::testing::Values("ha", "mmr"));

TEST(ThorU, PredictsAWithheldSliceOfObjectAffordancesWithConfidence) {
  // The paper's case from data: hide a fifth of the ObjCanBe triples (what an
  // object can be used for) and ask the learner for them.
  const Thor& thor = LoadThor();
  const int32_t can_be = thor.tensor.actions().Find("ObjCanBe");
  std::mt19937_64 rng(3);
  std::bernoulli_distribution hide(0.2);
  RelationTensor train(TensorKind::kGraph);
  for (const auto& n : thor.tensor.objects().names()) train.AddObject(n);
  for (const auto& n : thor.tensor.actions().names()) train.AddAction(n);
  std::vector<CellKey> hidden;
  for (const Cell& c : thor.tensor.cells()) {
    if (c.key.action == can_be && hide(rng)) {
      hidden.push_back(c.key);
    } else {
      ASSERT_TRUE(train.AddIds(c.key, c.score, c.weight).ok());
    }
  }
  ASSERT_GT(hidden.size(), 50u);
  // Random false cells: a hidden triple with its tail replaced by any entity
  // that gt does not pair with its object. Hard false cells: an object and
  // an action that both occur in ObjCanBe, just not together.
  std::vector<CellKey> random_false, hard_false;
  std::uniform_int_distribution<size_t> pick(0, hidden.size() - 1);
  std::uniform_int_distribution<int32_t> entity(0, thor.tensor.objects().size() - 1);
  while (random_false.size() < hidden.size()) {
    const CellKey k{hidden[pick(rng)].object, can_be, entity(rng)};
    if (!thor.filter.contains(PackKey(k))) random_false.push_back(k);
  }
  while (hard_false.size() < hidden.size()) {
    const CellKey k{hidden[pick(rng)].object, can_be, hidden[pick(rng)].role};
    if (!thor.filter.contains(PackKey(k))) hard_false.push_back(k);
  }
  FitOptions options;
  options.threads = 2;
  auto share = [](const std::vector<Prediction>& p, auto pred) {
    return static_cast<double>(std::count_if(p.begin(), p.end(), pred)) /
           static_cast<double>(p.size());
  };
  for (const char* name : {"ha", "mmr"}) {
    auto model = MakeLearner(name).value()->Fit(train, options);
    ROAR_ASSERT_OK(model);
    std::vector<Prediction> held(hidden.size()), rnd(random_false.size()), hard(hard_false.size());
    (*model)->Predict(hidden, held);
    (*model)->Predict(random_false, rnd);
    (*model)->Predict(hard_false, hard);
    // Calibrated: few cells reach 0.5, and those that do mostly hold; the
    // withheld cells score well above the false ones on average.
    const double held_accepted = share(held, [](const Prediction& p) { return p.score >= 0.5; });
    const double hard_accepted = share(hard, [](const Prediction& p) { return p.score >= 0.5; });
    const double random_rejected = share(rnd, [](const Prediction& p) { return p.score < 0.5; });
    auto mean = [](const std::vector<Prediction>& p) {
      double sum = 0;
      for (const auto& x : p) sum += x.score;
      return sum / static_cast<double>(p.size());
    };
    std::vector<double> labels(held.size(), 1.0), scores;
    labels.resize(held.size() + hard.size(), 0.0);
    for (const auto& p : held) scores.push_back(p.score);
    for (const auto& p : hard) scores.push_back(p.score);
    const double hard_auc = RocAuc(labels, scores);
    std::cout << name << ": withheld accepted " << held_accepted << " (hard false "
              << hard_accepted << "), mean probability " << mean(held) << " against "
              << mean(hard) << ", random false rejected "
              << random_rejected << ", AUC against hard false " << hard_auc << "\n";
    EXPECT_GE(held_accepted, 2 * hard_accepted) << name;
    EXPECT_GT(mean(held), 3 * mean(hard)) << name;
    EXPECT_GT(random_rejected, 0.85) << name;
    EXPECT_GT(hard_auc, 0.75) << name;
  }
}

TEST(Forbes, TheMaxMarginLearnerBeatsTheMajorityAndNearestNeighbourBaselines) {
  // The banana case on data: the test objects are known only by properties.
  auto f = LoadForbesSituated(testing::DataDir("forbes-physical-commonsense"));
  ROAR_ASSERT_OK(f);
  auto tensor = BuildTensor(TensorKind::kAffordance, f->train, f->features, f->test);
  ROAR_ASSERT_OK(tensor);
  const Vocabulary vocab{tensor->kind(), tensor->objects().names(), tensor->actions().names(),
                         tensor->roles().names()};
  auto keys = ToKeys(vocab, f->test);
  ROAR_ASSERT_OK(keys);
  std::vector<double> labels;
  for (const auto& c : f->test) labels.push_back(c.score);
  const double majority =
      EvaluateClassification(MajorityBaseline(*tensor), *keys, labels).auc.value;
  const double knn = EvaluateClassification(KnnBaseline(*tensor, 5), *keys, labels).auc.value;
  FitOptions options;
  options.threads = 2;
  auto sel =
      SelectAndFit(*MakeLearner("mmr").value(), *tensor, {}, options, /*group_by_object=*/true);
  ROAR_ASSERT_OK(sel);
  EXPECT_EQ(sel->metric.name, "auc");
  const ClassReport mmr = EvaluateClassification(ScorerOf(*sel->model), *keys, labels);
  EXPECT_GT(mmr.auc.value, knn);
  EXPECT_GT(mmr.auc.value, majority);
  EXPECT_GT(knn, 0.8);  // the baselines are real competitors
}

TEST(Validate, WithholdsCellsRefitsAndReportsAMetric) {
  const Thor& thor = LoadThor();
  FitOptions options;
  options.threads = 2;
  options.params = {{"loss", "squared"}};
  auto report = Validate(*MakeLearner("mmr").value(), thor.tensor, options, 0.1);
  ROAR_ASSERT_OK(report);
  EXPECT_EQ(report->metric.name, "mrr");
  EXPECT_GT(report->metric.value, 0.5);
  EXPECT_GT(report->auc, 0.9);
  EXPECT_GT(report->withheld, 100u);
  EXPECT_EQ(Validate(*MakeLearner("mmr").value(), thor.tensor, options, 1.5).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Baselines, MajorityAndNeighboursUseTheKnownScores) {
  RelationTensor t;
  ASSERT_TRUE(t.Add("a", "cut", "null", 1.0).ok());
  ASSERT_TRUE(t.Add("b", "cut", "null", 0.0).ok());
  ASSERT_TRUE(t.SetFeature("a", "sharp", 1).ok());
  ASSERT_TRUE(t.SetFeature("b", "sharp", 0).ok());
  ASSERT_TRUE(t.SetFeature("c", "sharp", 0.9).ok());
  const CellKey c{t.objects().Find("c"), 0, 0};
  double out = 0;
  MajorityBaseline(t)(std::span<const CellKey>(&c, 1), std::span<double>(&out, 1));
  EXPECT_DOUBLE_EQ(out, 0.5);
  KnnBaseline(t, 1)(std::span<const CellKey>(&c, 1), std::span<double>(&out, 1));
  EXPECT_DOUBLE_EQ(out, 1.0);  // c is most like a
}

}  // namespace
}  // namespace roar::learners
