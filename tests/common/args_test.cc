// Tests of the shared command-line parser.
#include "roar/common/args.h"

#include <gtest/gtest.h>

namespace roar::cli {
namespace {

TEST(ArgParser, ParsesOptionsFlagsAndPositionalsInAnyOrder) {
  std::string server = "127.0.0.1:50051", object;
  bool json = false;
  int limit = 5;
  double score = 0.5;
  std::vector<std::string> scene;
  ArgParser p("roar", "[options] OBJECT", "test");
  p.Option("server", &server, "ADDR", "server")
      .Flag("json", &json, "json")
      .Option("limit", &limit, "N", "limit")
      .Option("min-score", &score, "X", "score")
      .Option("scene", &scene, "A,B", "scene")
      .Positional("OBJECT", &object, "object");
  std::vector<std::string> args = {"--json", "spoon",       "--limit=3",   "--server",
                                   "h:1",    "--scene",     "knife, bowl", "--scene",
                                   "board",  "--min-score", "0.7"};
  auto r = p.Parse(args);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(r->help);
  EXPECT_TRUE(json);
  EXPECT_EQ(object, "spoon");
  EXPECT_EQ(limit, 3);
  EXPECT_EQ(server, "h:1");
  EXPECT_DOUBLE_EQ(score, 0.7);
  EXPECT_EQ(scene, (std::vector<std::string>{"knife", "bowl", "board"}));
}

TEST(ArgParser, ErrorsNameTheOffendingArgument) {
  int n = 0;
  std::string pos;
  ArgParser p("prog", "N", "test");
  p.Option("count", &n, "N", "count").Positional("NAME", &pos, "name");
  auto expect_error = [&](std::vector<std::string> args, const std::string& text) {
    auto r = p.Parse(args);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status();
  };
  expect_error({"x", "--bogus"}, "unknown option '--bogus'");
  expect_error({"x", "--count", "12a"}, "--count: expected an integer, got '12a'");
  expect_error({"x", "--count", "99999999999"}, "out of range");
  expect_error({"x", "--count"}, "option --count needs a value");
  expect_error({"x", "y"}, "unexpected argument 'y'");
  expect_error({}, "missing argument NAME");
}

TEST(ArgParser, HelpListsOptionsWithDefaults) {
  std::string listen = "127.0.0.1:50051";
  ArgParser p("roar-server", "[options]", "Serves ROAR.");
  p.Option("listen", &listen, "ADDR", "listening address");
  std::vector<std::string> args = {"--help"};
  auto r = p.Parse(args);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->help);
  std::string help = p.Help();
  EXPECT_NE(help.find("usage: roar-server [options]"), std::string::npos);
  EXPECT_NE(help.find("--listen ADDR"), std::string::npos);
  EXPECT_NE(help.find("(default: 127.0.0.1:50051)"), std::string::npos);
}

TEST(ArgParser, NegativeNumbersArePositionalsAndNoPrefixClearsFlags) {
  std::string value;
  bool color = true;
  ArgParser p("prog", "VALUE", "test");
  p.Positional("VALUE", &value, "value").Flag("color", &color, "color");
  std::vector<std::string> args = {"-0.5", "--no-color"};
  auto r = p.Parse(args);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(value, "-0.5");
  EXPECT_FALSE(color);
}

}  // namespace
}  // namespace roar::cli
