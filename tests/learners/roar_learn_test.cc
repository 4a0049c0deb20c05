// Tests of the roar-learn program, run as a user would.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "absl/strings/str_split.h"
#include "planted.h"
#include "roar_testing_core.h"

namespace roar::learners {
namespace {

using ::roar::testing::RunCommand;

std::string Write(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

TEST(RoarLearn, HelpListsTheCommandsAndEachCommandsOptions) {
  auto r = RunCommand({ROAR_LEARN_BINARY, "--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* cmd : {"eval", "fit", "predict", "forbes"}) {
    EXPECT_NE(r.out.find(cmd), std::string::npos) << cmd;
  }
  auto e = RunCommand({ROAR_LEARN_BINARY, "eval", "--help"});
  EXPECT_EQ(e.exit_code, 0);
  for (const char* flag : {"--train", "--valid", "--test", "--filter", "--features", "--learner",
                           "--json", "--threads"}) {
    EXPECT_NE(e.out.find(flag), std::string::npos) << flag;
  }
  EXPECT_EQ(RunCommand({ROAR_LEARN_BINARY, "train"}).exit_code, 2);
}

TEST(RoarLearn, FitsSavesAndPredictsEveryRequestedCell) {
  ::roar::testing::TempDir dir;
  const std::string model = (dir.path() / "salad.model").string();
  auto fit = RunCommand({ROAR_LEARN_BINARY, "fit", "--train", testing::Table2Csv(), "--learner",
                         "mmr", "--param", "loss=squared", "--out", model});
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  EXPECT_NE(fit.out.find("learner mmr"), std::string::npos);
  const std::string cells = Write(dir.path() / "cells.csv",
                                  "object,action,preposition\nknife,stir,with\nbanana,stir,with\n"
                                  "cleaver,stir,with\nspoon,cut,null\n");
  auto pred = RunCommand({ROAR_LEARN_BINARY, "predict", "--model", model, "--cells", cells});
  ASSERT_EQ(pred.exit_code, 0) << pred.err;
  std::vector<std::string> lines = absl::StrSplit(pred.out, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0], "object,action,role,score,confidence");
  for (size_t i = 1; i < lines.size(); ++i) {
    std::vector<std::string> f = absl::StrSplit(lines[i], ',');
    ASSERT_EQ(f.size(), 5u) << lines[i];
    const double score = std::stod(f[3]), confidence = std::stod(f[4]);
    EXPECT_GE(score, 0.0);
    EXPECT_LE(score, 1.0);
    EXPECT_GE(confidence, 0.0);
    EXPECT_LE(confidence, 1.0);
  }
  // The known (knife, stir, with) outscores (spoon, cut, null).
  EXPECT_GT(std::stod(std::vector<std::string>(absl::StrSplit(lines[1], ','))[3]),
            std::stod(std::vector<std::string>(absl::StrSplit(lines[4], ','))[3]));
  const std::string unknown =
      Write(dir.path() / "unknown.csv", "object,action,role\nmango,cut,null\n");
  auto bad = RunCommand({ROAR_LEARN_BINARY, "predict", "--model", model, "--cells", unknown});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_NE(bad.err.find("unknown object 'mango'"), std::string::npos) << bad.err;
}

TEST(RoarLearn, FitsWithTheLexiconAndNamesWhatItCannotUse) {
  ::roar::testing::TempDir dir;
  const std::string model = (dir.path() / "salad.model").string();
  // The salad table with the lexicon: WordNet knows its objects, and the fit
  // says how many it found.
  auto fit = RunCommand({ROAR_LEARN_BINARY, "fit", "--train", testing::Table2Csv(), "--learner",
                         "ha", "--lexicon", "wordnet", "--out", model});
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  EXPECT_NE(fit.err.find("objects found in WordNet"), std::string::npos) << fit.err;

  auto bad = RunCommand({ROAR_LEARN_BINARY, "fit", "--train", testing::Table2Csv(), "--lexicon",
                         "conceptnet", "--out", model});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--lexicon: expected wordnet or off, got 'conceptnet'"),
            std::string::npos)
      << bad.err;
  auto missing = RunCommand({ROAR_LEARN_BINARY, "fit", "--train", testing::Table2Csv(),
                             "--lexicon", "wordnet", "--lexicon-dir", dir.path().string(),
                             "--out", model});
  EXPECT_EQ(missing.exit_code, 3);
  EXPECT_NE(missing.err.find("wordnet-base"), std::string::npos) << missing.err;
}

TEST(RoarLearn, HoldoutRanksANeverSeenObjectsAffordancesBetterWithTheLexicon) {
  const std::string kitchen =
      std::string(ROAR_TEST_DATA) + "/../../robot/scenarios/salad/kitchen.csv";
  auto r = RunCommand({ROAR_LEARN_BINARY, "holdout", "--train", kitchen, "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_GE(j["scored_objects"].get<int>(), 30);
  // Each object's cells are withheld; its name's place in WordNet must carry
  // what its neighbours afford.
  EXPECT_GT(j["mean_auc_lexicon"]["value"].get<double>(),
            j["mean_auc_without"]["value"].get<double>() + 0.02);
  EXPECT_GT(j["lexicon_better"].get<int>(), j["scored_objects"].get<int>() / 2);
  bool pumpkin = false;
  for (const auto& o : j["objects"]) pumpkin = pumpkin || o["object"] == "pumpkin";
  EXPECT_TRUE(pumpkin);
  auto best = RunCommand({ROAR_LEARN_BINARY, "holdout", "--train", kitchen, "--learner", "best"});
  EXPECT_EQ(best.exit_code, 2);
  EXPECT_NE(best.err.find("holdout takes ha or mmr"), std::string::npos) << best.err;
}

TEST(RoarLearn, EvaluatesAGraphAsJsonNextToItsBaseline) {
  const std::string dir = testing::DataDir("robocse-thor-u");
  auto r = RunCommand({ROAR_LEARN_BINARY, "eval", "--train", dir + "/train.csv", "--valid",
                       dir + "/valid.csv", "--test", dir + "/test.csv", "--filter", dir + "/gt.csv",
                       "--learner", "ha", "--json", "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("progress"), std::string::npos);  // progress lines during the fit
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["task"], "link_prediction");
  ASSERT_EQ(j["results"].size(), 2u);
  EXPECT_EQ(j["results"][0]["name"], "ha");
  EXPECT_EQ(j["results"][1]["name"], "popularity");
  EXPECT_GT(j["results"][0]["mean"]["mrr"].get<double>(),
            j["results"][1]["mean"]["mrr"].get<double>());
  EXPECT_TRUE(j["results"][0]["head"].contains("hits10"));
  EXPECT_TRUE(j["results"][0]["mrr"].contains("low"));
  // By default the chosen model is refitted on train + valid.
  EXPECT_EQ(j["train_cells"].get<int>(), 1580);
  EXPECT_EQ(j["final_fit_cells"].get<int>(), 1580 + 192);
}

TEST(RoarLearn, FinalFitOnTrainOnlyWhenAsked) {
  const std::string dir = testing::DataDir("robocse-thor-u");
  auto r = RunCommand({ROAR_LEARN_BINARY, "eval", "--train", dir + "/train.csv", "--valid",
                       dir + "/valid.csv", "--test", dir + "/test.csv", "--learner", "ha",
                       "--param", "dims=16", "--final-fit", "train", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["final_fit_cells"].get<int>(), 1580);
  auto bad = RunCommand({ROAR_LEARN_BINARY, "eval", "--train", dir + "/train.csv", "--test",
                         dir + "/test.csv", "--final-fit", "everything"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--final-fit"), std::string::npos) << bad.err;
}

TEST(RoarLearn, BadInputExitsWithAClearMessage) {
  ::roar::testing::TempDir dir;
  const std::string train = testing::Table2Csv();
  auto unknown = RunCommand(
      {ROAR_LEARN_BINARY, "eval", "--train", train, "--test", train, "--learner", "svm"});
  EXPECT_EQ(unknown.exit_code, 3);
  EXPECT_NE(unknown.err.find("unknown learner 'svm'"), std::string::npos) << unknown.err;
  auto missing = RunCommand({ROAR_LEARN_BINARY, "fit", "--train", "/nonexistent.csv", "--out",
                             (dir.path() / "m").string()});
  EXPECT_EQ(missing.exit_code, 3);
  EXPECT_NE(missing.err.find("/nonexistent.csv"), std::string::npos);
  const std::string nan =
      Write(dir.path() / "nan.csv", "object,action,role,score\nknife,cut,with,nan\n");
  auto bad =
      RunCommand({ROAR_LEARN_BINARY, "fit", "--train", nan, "--out", (dir.path() / "m").string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("nan.csv:2:4"), std::string::npos) << bad.err;
  const std::string one = Write(dir.path() / "one.csv", "object,action,role\nknife,cut,with\n");
  auto single = RunCommand({ROAR_LEARN_BINARY, "fit", "--train", one, "--learner", "ha", "--param",
                            "dims=2", "--out", (dir.path() / "m").string()});
  EXPECT_EQ(single.exit_code, 2);
  EXPECT_NE(single.err.find("single object"), std::string::npos) << single.err;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A name that is not UTF-8 (Latin-1 "café") is refused where it is read,
// naming file, line and column; --json never aborts on it.
TEST(RoarLearn, NamesThatAreNotUtf8AreRefusedWithFileAndLine) {
  ::roar::testing::TempDir dir;
  const std::string thor = testing::DataDir("robocse-thor-u");
  const std::string train =
      Write(dir.path() / "train.csv", ReadAll(thor + "/train.csv") + "mirror.o,ObjIn\xE9,hall.r\n");
  const std::string test =
      Write(dir.path() / "test.csv", ReadAll(thor + "/test.csv") + "mirror.o,ObjIn\xE9,hall.r\n");
  auto r = RunCommand({ROAR_LEARN_BINARY, "eval", "--train", train, "--test", test, "--learner",
                       "ha", "--param", "dims=8", "--json", "--quiet"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(train + ":1582:15: byte 0xe9 is not valid UTF-8"), std::string::npos)
      << r.err;
}

// predict writes scores that read back as the very doubles the model gives
// (shortest round-trip text), for every cell of a large request.
TEST(RoarLearn, PredictWritesExactScoresForEveryCell) {
  ::roar::testing::TempDir dir;
  const std::string thor = testing::DataDir("robocse-thor-u");
  const std::string model_path = (dir.path() / "thor.model").string();
  auto fit = RunCommand({ROAR_LEARN_BINARY, "fit", "--train", thor + "/train.csv", "--learner",
                         "ha", "--param", "dims=16", "--out", model_path, "--quiet"});
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  auto model = LoadModelFile(model_path);
  ROAR_ASSERT_OK(model);
  const Vocabulary& v = (*model)->vocabulary();
  // Every (head, relation, tail) up to 60,000 cells.
  std::string csv = "head,relation,tail\n";
  std::vector<CellKey> keys;
  for (int32_t a = 0; a < static_cast<int32_t>(v.actions.size()) && keys.size() < 60000; ++a) {
    for (int32_t o = 0; o < static_cast<int32_t>(v.objects.size()) && keys.size() < 60000; ++o) {
      for (int32_t r = 0; r < static_cast<int32_t>(v.roles.size()) && keys.size() < 60000; ++r) {
        keys.push_back(CellKey{o, a, r});
        csv += v.objects[static_cast<size_t>(o)] + "," + v.actions[static_cast<size_t>(a)] + "," +
               v.roles[static_cast<size_t>(r)] + "\n";
      }
    }
  }
  ASSERT_GT(keys.size(), 10000u);
  const std::string cells = Write(dir.path() / "cells.csv", csv);
  const std::string out = (dir.path() / "scores.csv").string();
  auto pred = RunCommand(
      {ROAR_LEARN_BINARY, "predict", "--model", model_path, "--cells", cells, "--out", out});
  ASSERT_EQ(pred.exit_code, 0) << pred.err;
  std::vector<Prediction> expected(keys.size());
  (*model)->Predict(keys, expected);
  std::vector<std::string> lines = absl::StrSplit(ReadAll(out), '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), keys.size() + 1);
  EXPECT_EQ(lines[0], "head,relation,tail,score,confidence");
  for (size_t i = 0; i < keys.size(); ++i) {
    std::vector<std::string> f = absl::StrSplit(lines[i + 1], ',');
    ASSERT_EQ(f.size(), 5u) << lines[i + 1];
    ASSERT_EQ(f[0], v.objects[static_cast<size_t>(keys[i].object)]) << i;
    ASSERT_EQ(f[2], v.roles[static_cast<size_t>(keys[i].role)]) << i;
    ASSERT_EQ(std::stod(f[3]), expected[i].score) << lines[i + 1];
    ASSERT_EQ(std::stod(f[4]), expected[i].confidence) << lines[i + 1];
  }
}

}  // namespace
}  // namespace roar::learners
