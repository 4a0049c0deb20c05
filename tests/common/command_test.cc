// Tests of the command registry and dispatch shared by roar, roar-robot and roar-learn.
#include "roar/common/command.h"

#include <gtest/gtest.h>

namespace roar::cli {
namespace {

using ::testing::internal::CaptureStderr;
using ::testing::internal::CaptureStdout;
using ::testing::internal::GetCapturedStderr;
using ::testing::internal::GetCapturedStdout;

// What the last command run was given.
std::vector<std::string>& Received() {
  static std::vector<std::string> received;
  return received;
}

int RunPlan(std::span<const std::string> args) {
  Received().assign(args.begin(), args.end());
  return kExitOk;
}

int RunMissing(std::span<const std::string> args) {
  Received().assign(args.begin(), args.end());
  return kExitNotFound;
}

// What a run printed and returned.
struct Outcome {
  int code;
  std::string out, err;
};

class RunCommandLineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Received().clear();
    ASSERT_TRUE(commands_.Add("plan", "plan a task", Command{&RunPlan, "--domain D"}).ok());
    ASSERT_TRUE(commands_.Add("lookup", "find an object", Command{&RunMissing, "OBJECT"}).ok());
    program_.name = "prog";
    program_.summary = "Does things.";
    program_.epilog = "Exit codes: 0 ok, 2 usage error.";
  }
  Outcome Run(std::vector<std::string> args) {
    CaptureStdout();
    CaptureStderr();
    int code = RunCommandLine(program_, args, commands_);
    std::string out = GetCapturedStdout();
    return {code, out, GetCapturedStderr()};
  }
  CommandRegistry commands_{"command"};
  Program program_;
};

TEST_F(RunCommandLineTest, RunsTheNamedCommandOnTheOtherArgumentsAndReturnsItsExitCode) {
  auto plan = Run({"plan", "--domain", "d.pddl"});
  EXPECT_EQ(plan.code, kExitOk) << plan.err;
  EXPECT_EQ(Received(), (std::vector<std::string>{"--domain", "d.pddl"}));
  auto lookup = Run({"lookup", "unicorn"});
  EXPECT_EQ(lookup.code, kExitNotFound);
  EXPECT_EQ(Received(), std::vector<std::string>{"unicorn"});
}

TEST_F(RunCommandLineTest, AnUnknownCommandIsAUsageErrorNamingItWithTheCommandList) {
  auto r = Run({"frobnicate", "--x"});
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_TRUE(Received().empty());
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err.rfind("prog: unknown command 'frobnicate'\n", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("  lookup OBJECT    find an object\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("  plan --domain D  plan a task\n"), std::string::npos) << r.err;
}

TEST_F(RunCommandLineTest, HelpListsTheCommandsAndExitsZeroWithoutACommandItIsAUsageError) {
  for (const char* ask : {"--help", "-h", "help"}) {
    auto r = Run({ask});
    EXPECT_EQ(r.code, kExitOk) << ask;
    EXPECT_EQ(r.err, "") << ask;
    EXPECT_EQ(r.out.rfind("usage: prog COMMAND [ARGS...]\n\nDoes things.\n", 0), 0u) << r.out;
    EXPECT_LT(r.out.find("  lookup OBJECT"), r.out.find("  plan --domain D")) << r.out;
    EXPECT_NE(r.out.find("\nExit codes: 0 ok, 2 usage error.\n"), std::string::npos) << r.out;
  }
  auto none = Run({});
  EXPECT_EQ(none.code, kExitUsage);
  EXPECT_NE(none.out.find("commands:\n"), std::string::npos) << none.out;
  EXPECT_TRUE(Received().empty());
}

TEST_F(RunCommandLineTest, GlobalOptionsMayComeBeforeTheCommandAndReachIt) {
  program_.global_options = [](ArgParser& p) {
    static std::string server;
    static bool json = false;
    p.Option("server", &server, "ADDR", "the server").Flag("json", &json, "print JSON");
  };
  // The value of a global option is not the command.
  auto r = Run({"--server", "lookup", "--json", "plan", "x"});
  EXPECT_EQ(r.code, kExitOk) << r.err;
  EXPECT_EQ(Received(), (std::vector<std::string>{"--server", "lookup", "--json", "x"}));
  auto help = Run({"--help"});
  EXPECT_NE(help.out.find("--server ADDR"), std::string::npos) << help.out;
  auto bad = Run({"--colour"});
  EXPECT_EQ(bad.code, kExitUsage);
  EXPECT_EQ(bad.err, "prog: unknown option '--colour' (see prog --help)\n");
  auto missing = Run({"--server"});
  EXPECT_EQ(missing.code, kExitUsage);
  EXPECT_NE(missing.err.find("--server needs a value"), std::string::npos) << missing.err;
}

TEST(CommandRegistrar, RegistersIntoTheProgramsCommands) {
  static const CommandRegistrar kEcho("test-echo", "echo its arguments", &RunPlan, "ARGS...");
  auto found = Commands().Find("test-echo");
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ((*found)->summary, "echo its arguments");
  EXPECT_EQ((*found)->value.synopsis, "ARGS...");
  EXPECT_DEATH(CommandRegistrar("test-echo", "again", &RunMissing),
               "command 'test-echo' is registered twice");
}

TEST(ParseOrExit, ErrorsAreUsageErrorsWithThePrefixHelpExitsZero) {
  std::string object;
  ArgParser p("roar affordances", "OBJECT", "Lists affordances.");
  p.Positional("OBJECT", &object, "the object");
  std::vector<std::string> bad = {"--nope"};
  CaptureStderr();
  EXPECT_EQ(p.ParseOrExit(bad, "roar"), kExitUsage);
  EXPECT_EQ(GetCapturedStderr(), "roar: unknown option '--nope' (see roar affordances --help)\n");
  std::vector<std::string> none;
  CaptureStderr();
  EXPECT_EQ(p.ParseOrExit(none), kExitUsage);
  EXPECT_EQ(GetCapturedStderr(),
            "roar affordances: missing argument OBJECT (see roar affordances --help)\n");
  std::vector<std::string> help = {"--help"};
  CaptureStdout();
  EXPECT_EQ(p.ParseOrExit(help), kExitOk);
  EXPECT_EQ(GetCapturedStdout(), p.Help());
  std::vector<std::string> good = {"banana"};
  EXPECT_EQ(p.ParseOrExit(good), std::nullopt);
  EXPECT_EQ(object, "banana");
}

TEST(ExitCodeFor, MapsStatusCodesOneWay) {
  EXPECT_EQ(ExitCodeFor(absl::OkStatus()), kExitOk);
  EXPECT_EQ(ExitCodeFor(absl::NotFoundError("x")), kExitNotFound);
  EXPECT_EQ(ExitCodeFor(absl::InvalidArgumentError("x")), kExitUsage);
  EXPECT_EQ(ExitCodeFor(absl::OutOfRangeError("x")), kExitUsage);
  EXPECT_EQ(ExitCodeFor(absl::UnavailableError("x")), kExitServer);
  EXPECT_EQ(ExitCodeFor(absl::DeadlineExceededError("x")), kExitServer);
  EXPECT_EQ(ExitCodeFor(absl::InternalError("x")), kExitServer);
  EXPECT_EQ(ExitCodeFor(absl::FailedPreconditionError("x")), kExitFailure);
  EXPECT_EQ(ExitCodeFor(absl::PermissionDeniedError("x")), kExitFailure);
  CaptureStderr();
  EXPECT_EQ(FailWith("prog", absl::NotFoundError("no such file"), kExitNotFound), kExitNotFound);
  EXPECT_EQ(GetCapturedStderr(), "prog: no such file\n");
}

}  // namespace
}  // namespace roar::cli
