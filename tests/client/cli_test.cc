// Tests of the roar command-line client against a real server.
#include <filesystem>
#include <fstream>

#include "roar/client/client.h"
#include "roar_testing.h"

namespace roar {
namespace {
using roar::testing::CliBinary;
using roar::testing::RunCommand;
using roar::testing::SourcePath;
using roar::testing::TempDir;
using roar::testing::WaitFor;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = roar::testing::StartServer();
    ASSERT_NE(server_, nullptr);
  }
  roar::testing::CommandResult Roar(std::vector<std::string> args) {
    std::vector<std::string> argv = {CliBinary(), "--server", server_->address()};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunCommand(argv);
  }
  // Imports Table II and waits until the read model has it.
  void ImportTable2() {
    auto r = Roar({"import", SourcePath("robot/scenarios/salad/roar-table2.csv")});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("imported 16 observations"), std::string::npos) << r.out;
    ASSERT_TRUE(WaitFor([&] { return Roar({"affordances", "knife"}).exit_code == 0; }));
  }
  std::unique_ptr<server::Server> server_;
};

TEST_F(Cli, HealthPrintsServingAndJson) {
  auto plain = Roar({"health"});
  EXPECT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_NE(plain.out.find("SERVING"), std::string::npos);
  // Global options are accepted after the command too.
  auto json = RunCommand({CliBinary(), "health", "--json", "--server", server_->address()});
  EXPECT_EQ(json.exit_code, 0) << json.err;
  EXPECT_NE(json.out.find("\"status\":\"SERVING\""), std::string::npos) << json.out;
}

TEST_F(Cli, ImportIsIdempotentAndFeedsAffordancesAndSubstitutes) {
  ImportTable2();
  auto again = Roar({"import", SourcePath("robot/scenarios/salad/roar-table2.csv")});
  EXPECT_EQ(again.exit_code, 0);
  EXPECT_NE(again.out.find("0 new, 16 already stored"), std::string::npos) << again.out;
  auto banana = Roar({"affordances", "banana"});
  EXPECT_EQ(banana.exit_code, 0);
  for (const char* p : {"PPObj", "cutObj", "dropObj", "known", "import x1"}) {
    EXPECT_NE(banana.out.find(p), std::string::npos) << p << "\n" << banana.out;
  }
  auto json = Roar({"affordances", "banana", "--json"});
  EXPECT_EQ(json.exit_code, 0);
  EXPECT_NE(json.out.find("\"source\":\"SOURCE_IMPORT\""), std::string::npos) << json.out;
  auto subs = Roar({"substitutes", "spoon", "--scene", "knife,board,bowl"});
  EXPECT_EQ(subs.exit_code, 0) << subs.err;
  EXPECT_NE(subs.out.find("knife"), std::string::npos) << subs.out;
  EXPECT_NE(subs.out.find("unknown to ROAR: bowl"), std::string::npos) << subs.out;
  auto objects = Roar({"objects", "--with", "cutWith,stirWith"});
  EXPECT_NE(objects.out.find("1 object with cutWith, stirWith"), std::string::npos) << objects.out;
  auto score = Roar({"score", "knife", "stir", "with"});
  EXPECT_NE(score.out.find("stirWith"), std::string::npos) << score.out;
  auto preds = Roar({"predicates"});
  EXPECT_NE(preds.out.find("dropFrom"), std::string::npos) << preds.out;
  auto list = Roar({"list", "objects", "--prefix", "c"});
  EXPECT_EQ(list.out, "carrot\ncleaver\ncucumber\n");
}

TEST_F(Cli, ObserveMakesANewSubstitutionPossible) {
  ImportTable2();
  auto before = Roar({"substitutes", "knife", "--scene", "spoon"});
  EXPECT_NE(before.out.find("no scene object holds cutWith"), std::string::npos) << before.out;
  auto obs = Roar({"observe", "spoon", "cut", "with", "0.9", "--source", "execution"});
  EXPECT_EQ(obs.exit_code, 0) << obs.err;
  EXPECT_NE(obs.out.find("stored as local/"), std::string::npos);
  ASSERT_TRUE(WaitFor([&] {
    return Roar({"substitutes", "knife", "--scene", "spoon"}).out.find("spoon  ") !=
           std::string::npos;
  }));
}

TEST_F(Cli, BadFilesNameTheLineAndExitCodesTellErrorsApart) {
  TempDir dir;
  std::string bad = (dir.path() / "bad.csv").string();
  std::ofstream(bad) << "object,action,preposition,predicate,score\n"
                        "knife,cut,with,cutWith,1\n"
                        "spoon,stir,with,stirWith,high\n";
  auto r = Roar({"import", bad});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.csv:3: score 'high' is not a number in [0, 1]"), std::string::npos)
      << r.err;
  std::ofstream(bad) << "object,verb,score\nknife,cut,1\n";
  r = Roar({"import", bad});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.csv:1: unknown column 'verb'"), std::string::npos) << r.err;
  r = Roar({"import", (dir.path() / "missing.csv").string()});
  EXPECT_EQ(r.exit_code, 3);
  r = Roar({"affordances", "unicorn"});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("'unicorn' is not known"), std::string::npos);
  r = Roar({"observe", "cup", "pour", "from", "1.5"});
  EXPECT_EQ(r.exit_code, 2);
  r = Roar({"substitutes", "spoon"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--scene is required"), std::string::npos);
  auto down = RunCommand({CliBinary(), "--server", "127.0.0.1:1", "--timeout-ms", "300", "health"});
  EXPECT_EQ(down.exit_code, 4) << down.err;
  EXPECT_NE(down.err.find("127.0.0.1:1"), std::string::npos) << down.err;
  auto unknown = RunCommand({CliBinary(), "frobnicate"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("unknown command 'frobnicate'"), std::string::npos);
  auto help = RunCommand({CliBinary(), "--help"});
  EXPECT_EQ(help.exit_code, 0);
  for (const char* c : {"affordances", "substitutes", "import", "watch", "features"}) {
    EXPECT_NE(help.out.find(c), std::string::npos) << c;
  }
  auto sub_help = Roar({"import", "--help"});
  EXPECT_EQ(sub_help.exit_code, 0);
  EXPECT_NE(sub_help.out.find("preposition"), std::string::npos);
}

TEST_F(Cli, FeaturesImportAndShow) {
  TempDir dir;
  std::string file = (dir.path() / "features.csv").string();
  std::ofstream(file) << "object,length,edible\nbanana,0.18,1\nknife,0.25,\n";
  auto r = Roar({"features", "import", file});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("set 3 features of 2 objects"), std::string::npos) << r.out;
  auto show = Roar({"features", "show", "banana", "knife"});
  EXPECT_EQ(show.exit_code, 0) << show.err;
  EXPECT_NE(show.out.find("0.1800"), std::string::npos) << show.out;
  EXPECT_EQ(show.out.find("knife    edible"), std::string::npos);
}

TEST_F(Cli, WatchPrintsChanges) {
  ImportTable2();
  roar::testing::Subprocess watch(
      {CliBinary(), "--server", server_->address(), "watch", "--count", "1"});
  ASSERT_TRUE(WaitFor([&] { return watch.Stdout().find("hello") != std::string::npos; }));
  auto obs = Roar({"observe", "banana", "stir", "with", "0.3"});
  ASSERT_EQ(obs.exit_code, 0);
  auto code = watch.Wait(std::chrono::seconds(10));
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
  EXPECT_NE(watch.Stdout().find("facts banana: cutObj, dropObj, PPObj, stirWith"),
            std::string::npos)
      << watch.Stdout();
}

TEST(CliLearn, TrainsListsActivatesAndRollsBackModels) {
  auto options = roar::testing::ServerOptionsFor(roar::testing::FreshDatabase());
  options.learning.learners = {"ha"};
  options.learning.retrain_after_observations = 0;
  auto server = server::Server::Start(options);
  ROAR_ASSERT_OK(server);
  auto roar = [&](std::vector<std::string> args) {
    std::vector<std::string> argv = {CliBinary(), "--server", (*server)->address()};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunCommand(argv);
  };
  ASSERT_EQ(roar({"import", SourcePath("robot/scenarios/salad/roar-table2.csv")}).exit_code, 0);
  auto models = roar({"learn", "models"});
  EXPECT_EQ(models.exit_code, 0) << models.err;
  EXPECT_EQ(models.out, "0 models\n");

  // Table II alone is too little evidence to judge a model: skipped, exit 0.
  auto skipped = roar({"learn", "train", "--learner", "ha", "--wait"});
  ASSERT_EQ(skipped.exit_code, 0) << skipped.err;
  EXPECT_NE(skipped.out.find("job 1 skipped: not enough evidence: 16 known cells"),
            std::string::npos)
      << skipped.out;
  EXPECT_EQ(roar({"learn", "models"}).out, "0 models\n");
  // With the salad's and a wider kitchen's knowledge a model is judged and promoted.
  ASSERT_EQ(roar({"import", SourcePath("robot/scenarios/salad/knowledge.csv")}).exit_code, 0);
  ASSERT_EQ(roar({"import", SourcePath("robot/scenarios/salad/kitchen.csv")}).exit_code, 0);
  auto train = roar({"learn", "train", "--learner", "ha", "--wait"});
  ASSERT_EQ(train.exit_code, 0) << train.err;
  EXPECT_NE(train.out.find("job 2 succeeded: model 1"), std::string::npos) << train.out;
  EXPECT_NE(train.err.find("validating ha"), std::string::npos) << "the log, as it goes";
  // The same learner on the same data is not worse: promoted.
  auto queued = roar({"learn", "train", "--param", "dims=16"});
  EXPECT_EQ(queued.exit_code, 0) << queued.err;
  EXPECT_NE(queued.out.find("job 3 queued"), std::string::npos) << queued.out;
  ASSERT_TRUE(WaitFor(
      [&] { return roar({"learn", "jobs", "3"}).out.find("succeeded") != std::string::npos; },
      std::chrono::seconds(30)));

  auto jobs = roar({"learn", "jobs"});
  EXPECT_EQ(jobs.exit_code, 0);
  EXPECT_NE(jobs.out.find("3 jobs"), std::string::npos) << jobs.out;
  EXPECT_NE(jobs.out.find("skipped"), std::string::npos) << jobs.out;
  EXPECT_NE(jobs.out.find("request"), std::string::npos) << jobs.out;
  auto one = roar({"learn", "jobs", "2"});
  EXPECT_NE(one.out.find("| "), std::string::npos) << "a job's log\n" << one.out;
  models = roar({"learn", "models"});
  EXPECT_NE(models.out.find("2 models"), std::string::npos) << models.out;
  EXPECT_NE(models.out.find("active"), std::string::npos) << models.out;
  for (const char* figure : {"AUC ", "log-loss ", "Brier ", "ECE ", "(base ", "holding + "}) {
    EXPECT_NE(models.out.find(figure), std::string::npos) << figure << "\n" << models.out;
  }
  EXPECT_NE(models.out.find("dims=16"), std::string::npos) << models.out;
  EXPECT_EQ(models.out.find("rejected"), std::string::npos) << models.out;
  // The reliability diagram, as a table and as a PNG.
  const std::string png = ::testing::TempDir() + "/roar-cli-reliability.png";
  std::filesystem::remove(png);
  auto reliability = roar({"learn", "reliability", "1", "--plot", png});
  EXPECT_EQ(reliability.exit_code, 0) << reliability.err;
  EXPECT_NE(reliability.out.find("mean predicted"), std::string::npos) << reliability.out;
  EXPECT_NE(reliability.out.find("[0.9, 1.0)"), std::string::npos) << reliability.out;
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
  EXPECT_EQ(roar({"learn", "reliability", "99"}).exit_code, 3);
  EXPECT_EQ(roar({"learn", "reliability", "0"}).exit_code, 2);
  auto json = roar({"learn", "models", "--json"});
  EXPECT_NE(json.out.find("\"training_size\""), std::string::npos) << json.out;

  auto activate = roar({"learn", "activate", "1"});
  EXPECT_EQ(activate.exit_code, 0) << activate.err;
  EXPECT_EQ(activate.out, "model 1 (ha) is active\n");
  auto rollback = roar({"learn", "rollback"});
  EXPECT_EQ(rollback.exit_code, 0) << rollback.err;
  EXPECT_EQ(rollback.out, "model 2 (ha) is active\n");
  EXPECT_NE(roar({"learn", "models"}).out.find("retired"), std::string::npos);
  EXPECT_EQ(roar({"learn", "activate", "99"}).exit_code, 3);
  EXPECT_EQ(roar({"learn", "activate", "x"}).exit_code, 2);
  EXPECT_EQ(roar({"learn", "jobs", "77"}).exit_code, 3);
  EXPECT_EQ(roar({"learn", "train", "--learner", "nope"}).exit_code, 2);
  EXPECT_EQ(roar({"learn", "fly"}).exit_code, 2);
}

}  // namespace
}  // namespace roar
