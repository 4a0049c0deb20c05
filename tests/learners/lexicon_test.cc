// Tests of the WordNet lexicon on the real database files (scripts/install-deps
// installs wordnet-base), and of its errors on broken ones.
#include "roar/learners/lexicon.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "roar/learners/learner.h"
#include "roar_testing_core.h"

namespace roar::learners {
namespace {

const Lexicon& WordNet() {
  static const std::shared_ptr<const Lexicon> lexicon = [] {
    auto l = Lexicon::Open(Lexicon::DefaultDir());
    EXPECT_TRUE(l.ok()) << l.status();
    return l.ok() ? *l : nullptr;
  }();
  if (lexicon == nullptr) std::abort();  // reported above
  return *lexicon;
}

bool Reaches(const LexicalEntry& entry, const std::string& sense) {
  return std::find(entry.hypernyms.begin(), entry.hypernyms.end(), sense) !=
         entry.hypernyms.end();
}

bool HasFeature(const std::vector<LexicalFeature>& features, const std::string& name) {
  return std::any_of(features.begin(), features.end(),
                     [&](const LexicalFeature& f) { return f.name == name; });
}

TEST(Lexicon, ReadsTheWholeNounDatabase) {
  // WordNet 3.0 has 82,115 noun synsets.
  EXPECT_EQ(WordNet().size(), 82115u);
}

TEST(Lexicon, PumpkinReachesVegetableAndKnifeReachesEdgeTool) {
  const LexicalEntry pumpkin = WordNet().Lookup("pumpkin");
  ASSERT_GE(pumpkin.sense, 0) << pumpkin.note;
  EXPECT_EQ(pumpkin.senses, 2);
  // Without context the most frequent sense, the plant, wins.
  EXPECT_EQ(pumpkin.sense_name, "pumpkin.n.01");
  EXPECT_EQ(pumpkin.lexfile, "noun.plant");

  const LexicalEntry knife = WordNet().Lookup("knife");
  ASSERT_GE(knife.sense, 0);
  EXPECT_EQ(knife.sense_name, "knife.n.01");
  EXPECT_TRUE(Reaches(knife, "edge_tool.n.01")) << knife.note;
  EXPECT_EQ(knife.lexfile, "noun.artifact");
  EXPECT_TRUE(HasFeature(WordNet().Features(knife.sense), "lex:part:blade.n.09"));
}

TEST(Lexicon, ChoosesTheSenseByTheKnownObjects) {
  // Among foods the pumpkin is the food sense, which reaches vegetable.
  std::vector<SenseId> kitchen;
  for (const char* food : {"zucchini", "carrot", "potato"}) {
    auto senses = WordNet().Senses(food);
    ASSERT_FALSE(senses.empty()) << food;
    for (SenseId s : senses) {
      if (WordNet().Lexfile(s) == "noun.food") kitchen.push_back(s);
    }
  }
  ASSERT_FALSE(kitchen.empty());
  const LexicalEntry pumpkin = WordNet().Lookup("pumpkin", "", kitchen);
  EXPECT_EQ(pumpkin.sense_name, "pumpkin.n.02");
  EXPECT_EQ(pumpkin.lexfile, "noun.food");
  EXPECT_TRUE(Reaches(pumpkin, "vegetable.n.01")) << pumpkin.note;
  EXPECT_NE(pumpkin.note.find("of a kind the known objects are"), std::string::npos) << pumpkin.note;
}

TEST(Lexicon, MatchesCompoundsPluralsAndCase) {
  EXPECT_EQ(WordNet().Senses("hot dog"), WordNet().Senses("hot_dog"));
  EXPECT_FALSE(WordNet().Senses("Hot-Dog").empty());
  EXPECT_EQ(WordNet().Senses("knives"), WordNet().Senses("knife"));
  EXPECT_EQ(WordNet().Senses("tomatoes"), WordNet().Senses("tomato"));
  EXPECT_EQ(WordNet().Senses("cups"), WordNet().Senses("cup"));
  EXPECT_FALSE(WordNet().Senses("glass").empty());
  // A compound WordNet lacks falls back to its head word.
  const LexicalEntry board = WordNet().Lookup("chopping_board_xl");
  EXPECT_TRUE(board.sense < 0 || board.note.find("head word") != std::string::npos);
  const LexicalEntry racket = WordNet().Lookup("squash_racket");
  EXPECT_GE(racket.sense, 0);
  // Names as data sets write them: type tags, CamelCase, words run together.
  EXPECT_EQ(WordNet().Lookup("egg.o").sense_name, "egg.n.01");
  EXPECT_EQ(WordNet().Lookup("CoffeeMaker").sense_name, "coffee_maker.n.01");
  EXPECT_EQ(WordNet().Lookup("remotecontrol").sense_name, "remote_control.n.01");
  const LexicalEntry spray = WordNet().Lookup("spraybottle.o");
  EXPECT_EQ(spray.sense_name, "bottle.n.01") << spray.note;
  EXPECT_NE(spray.note.find("head word 'bottle'"), std::string::npos) << spray.note;
}

TEST(Lexicon, AnUnknownWordIsReportedNotAnError) {
  const LexicalEntry unknown = WordNet().Lookup("qwzxv");
  EXPECT_EQ(unknown.sense, -1);
  EXPECT_EQ(unknown.senses, 0);
  EXPECT_NE(unknown.note.find("WordNet does not know 'qwzxv'"), std::string::npos);
  EXPECT_TRUE(WordNet().Senses("").empty());

  // It falls back to its category.
  const LexicalEntry by_category = WordNet().Lookup("qwzxv", "cucumber");
  ASSERT_GE(by_category.sense, 0);
  EXPECT_TRUE(by_category.from_category);
  EXPECT_NE(by_category.note.find("category 'cucumber'"), std::string::npos);

  const LexicalEntry neither = WordNet().Lookup("qwzxv", "vbnmq");
  EXPECT_EQ(neither.sense, -1);
  EXPECT_NE(neither.note.find("neither 'qwzxv' nor its category 'vbnmq'"), std::string::npos);
}

TEST(Lexicon, SimilarityRanksRelatedObjectsHigher) {
  const auto sense = [](const char* w, const char* lexfile) {
    for (SenseId s : WordNet().Senses(w)) {
      if (WordNet().Lexfile(s) == lexfile) return s;
    }
    ADD_FAILURE() << w << " has no sense in " << lexfile;
    return SenseId{-1};
  };
  const SenseId pumpkin = sense("pumpkin", "noun.food");
  const SenseId cucumber = sense("cucumber", "noun.food");
  const SenseId brick = sense("brick", "noun.artifact");
  EXPECT_DOUBLE_EQ(WordNet().Similarity(pumpkin, pumpkin), 1.0);
  EXPECT_GT(WordNet().Similarity(pumpkin, cucumber), WordNet().Similarity(pumpkin, brick));
  EXPECT_GT(WordNet().Similarity(pumpkin, cucumber), 0.7);
  EXPECT_LT(WordNet().Similarity(pumpkin, brick), 0.5);
  EXPECT_DOUBLE_EQ(WordNet().Similarity(pumpkin, brick), WordNet().Similarity(brick, pumpkin));
  EXPECT_EQ(WordNet().Similarity(-1, brick), 0.0);
  // Never above 1, however the hypernym paths run (two senses whose deepest
  // common hypernym lies deeper than one's shortest path to the root).
  for (const char* x : {"brick", "counter", "pumpkin", "knife", "bowl", "board", "spoon"}) {
    for (const char* y : {"brick", "counter", "pumpkin", "knife", "bowl", "board", "spoon"}) {
      for (SenseId p : WordNet().Senses(x)) {
        for (SenseId q : WordNet().Senses(y)) {
          const double s = WordNet().Similarity(p, q);
          EXPECT_LE(s, p == q ? 1.0 : 1.0 - 1e-9) << WordNet().SenseName(p) << " "
                                                   << WordNet().SenseName(q);
          EXPECT_GE(s, 0.0);
        }
      }
    }
  }
}

TEST(Lexicon, FeaturesWeighGeneralAncestorsLess) {
  const SenseId knife = WordNet().Senses("knife").front();
  const auto features = WordNet().Features(knife);
  double self = 0, tool = 0;
  for (const auto& f : features) {
    if (f.name == "lex:is:knife.n.01") self = f.value;
    if (f.name == "lex:is:edge_tool.n.01") tool = f.value;
    EXPECT_NE(f.name, "lex:is:entity.n.01") << "the root carries no information";
    EXPECT_GT(f.value, 0.0) << f.name;
    EXPECT_LE(f.value, 1.0) << f.name;
  }
  EXPECT_EQ(self, 1.0);
  EXPECT_GT(tool, 0.5);
  EXPECT_LT(tool, 1.0);
  EXPECT_TRUE(HasFeature(features, "lex:file:noun.artifact"));
  EXPECT_TRUE(std::is_sorted(features.begin(), features.end(),
                             [](const auto& a, const auto& b) { return a.name < b.name; }));
}

TEST(Lexicon, AddsFeaturesToATensorWithSensesChosenByEvidence) {
  RelationTensor tensor;
  // Known objects whose most frequent senses are foods.
  ROAR_ASSERT_OK(tensor.Add("bread", "cut", "obj", 1.0));
  ROAR_ASSERT_OK(tensor.Add("potato", "cut", "obj", 1.0));
  ROAR_ASSERT_OK(tensor.Add("tomato", "cut", "obj", 1.0));
  tensor.AddObject("pumpkin");
  tensor.AddObject("grk123");
  tensor.AddObject("xqmystery");
  auto report = AddLexicalFeatures(WordNet(), &tensor, {{"xqmystery", "tomato"}}, 2.0);
  ROAR_ASSERT_OK(report);
  ASSERT_EQ(report->entries.size(), 6u);
  EXPECT_EQ(report->unknown, std::vector<std::string>{"grk123"});
  EXPECT_EQ(report->by_category, std::vector<std::string>{"xqmystery"});
  const int32_t pumpkin = tensor.objects().Find("pumpkin");
  EXPECT_FALSE(tensor.FeaturesOf(pumpkin).empty());
  EXPECT_TRUE(tensor.FeaturesOf(tensor.objects().Find("grk123")).empty());
  bool scaled = false;
  for (const auto& [feature, value] : tensor.FeaturesOf(pumpkin)) {
    EXPECT_TRUE(IsLexicalFeature(tensor.features().Name(feature)));
    if (tensor.features().Name(feature) == "lex:file:noun.food") scaled = value == 2.0;
  }
  // Bread, potato and tomato pull the pumpkin to its food sense.
  EXPECT_TRUE(scaled);
  EXPECT_EQ(report->entries[static_cast<size_t>(pumpkin)].sense_name, "pumpkin.n.02");
  EXPECT_FALSE(AddLexicalFeatures(WordNet(), &tensor, {}, 0.0).ok());
}

// Both learners place an object they have no cell of by its lexical
// features: a pumpkin is cut like the vegetables, a hatchet cuts like the
// tools — and without the lexicon they cannot tell.
class LexicalLearners : public ::testing::TestWithParam<const char*> {};
INSTANTIATE_TEST_SUITE_P(Both, LexicalLearners, ::testing::Values("ha", "mmr"));

TEST_P(LexicalLearners, PlaceANeverObservedObjectNextToWhatItResembles) {
  RelationTensor t;
  for (const char* veg : {"cucumber", "carrot", "zucchini", "potato", "onion"}) {
    ROAR_ASSERT_OK(t.Add(veg, "cut", "null"));
    ROAR_ASSERT_OK(t.Add(veg, "peel", "null"));
  }
  for (const char* tool : {"knife", "cleaver", "saw", "axe", "scissors"}) {
    ROAR_ASSERT_OK(t.Add(tool, "cut", "with"));
    ROAR_ASSERT_OK(t.Add(tool, "hold", "null"));
  }
  t.AddObject("pumpkin");
  t.AddObject("hatchet");
  auto report = AddLexicalFeatures(WordNet(), &t);
  ROAR_ASSERT_OK(report);
  ASSERT_TRUE(report->unknown.empty());
  // (score as the thing cut, score as the cutter) of `object`.
  const auto scores = [&](const char* weight, const char* object) {
    FitOptions options;
    options.params = {{"lexicon_weight", weight}};
    if (std::string(GetParam()) == "ha") options.params["dims"] = "2";
    auto model = MakeLearner(GetParam()).value()->Fit(t, options);
    EXPECT_TRUE(model.ok()) << model.status();
    if (!model.ok()) return std::pair(0.0, 0.0);
    auto as_object = (*model)->Predict(object, "cut", "null");
    auto as_tool = (*model)->Predict(object, "cut", "with");
    EXPECT_TRUE(as_object.ok() && as_tool.ok());
    return std::pair(as_object->score, as_tool->score);
  };
  const auto [pumpkin_cut, pumpkin_cutter] = scores("3", "pumpkin");
  const auto [hatchet_cut, hatchet_cutter] = scores("3", "hatchet");
  EXPECT_GT(pumpkin_cut, hatchet_cut + 0.1) << "the pumpkin is cut";
  EXPECT_GT(hatchet_cutter, pumpkin_cutter + 0.03) << "the hatchet cuts";
  // Without the lexicon both are nothing but unknown objects.
  EXPECT_NEAR(scores("0", "pumpkin").first, scores("0", "hatchet").first, 1e-9);
}

TEST(Lexicon, MissingOrBrokenFilesAreClearErrors) {
  testing::TempDir dir;
  auto missing = Lexicon::Open(dir.path().string());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("wordnet-base"), std::string::npos);

  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir.path() / name) << text;
  };
  write("data.noun",
        "  1 licence line\n"
        "00000010 03 n 01 entity 0 000 | a root\n"
        "00000020 03 n 01 thing 0 001 @ 00000010 n 0000 | a thing\n");
  write("index.noun", "entity n 1 0 1 0 00000010\nthing n 1 1 @ 1 0 00000020\n");
  write("noun.exc", "");
  auto tiny = Lexicon::Open(dir.path().string());
  ROAR_ASSERT_OK(tiny);
  EXPECT_EQ((*tiny)->size(), 2u);
  EXPECT_EQ((*tiny)->Lookup("things").sense_name, "thing.n.01");
  EXPECT_EQ((*tiny)->Depth((*tiny)->Senses("thing").front()), 1);

  write("index.noun", "entity n 1 0 1 0 00000010\nthing n 1 1 @ 1 0 00000099\n");
  auto dangling = Lexicon::Open(dir.path().string());
  ASSERT_FALSE(dangling.ok());
  EXPECT_NE(dangling.status().message().find("index.noun:2"), std::string::npos)
      << dangling.status();

  write("data.noun", "00000010 03 n zz entity 0 000 | a root\n");
  auto bad = Lexicon::Open(dir.path().string());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("data.noun:1: bad word count 'zz'"), std::string::npos)
      << bad.status();
}

}  // namespace
}  // namespace roar::learners
