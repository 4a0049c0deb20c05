// Tests of the shared command-line parser.
#include "roar/common/args.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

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

// A configuration file written for one test, removed after it.
class ConfigFileTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& text) {
    path_ = (std::filesystem::temp_directory_path() /
             ("roar-args-test-" + std::to_string(::getpid()) + ".conf"))
                .string();
    std::ofstream(path_) << text;
    return path_;
  }
  void TearDown() override {
    if (!path_.empty()) std::filesystem::remove(path_);
  }
  std::string path_;
};

TEST_F(ConfigFileTest, FileSetsOptionsAndTheCommandLineOverridesIt) {
  std::string listen = "127.0.0.1:50051", site = "local", config;
  int connections = 4;
  bool verbose = false;
  std::vector<std::string> peers = {"default"};
  ArgParser p("roar-server", "[options]", "test");
  p.ConfigFile("config", &config, "configuration file")
      .Option("listen", &listen, "ADDR", "listen")
      .Option("site", &site, "NAME", "site")
      .Option("db-connections", &connections, "N", "connections")
      .Flag("verbose", &verbose, "verbose")
      .Option("peers", &peers, "A,B", "peers");
  std::string file = Write(
      "# a comment\n\n  listen = 0.0.0.0:7700\nsite = \" lab a \"\ndb-connections=8\n"
      "verbose = true\npeers = x, y\n");
  // --config comes after the flags it does not override: the file is applied first.
  std::vector<std::string> args = {"--db-connections", "2", "--peers", "z", "--config", file};
  auto r = p.Parse(args);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(listen, "0.0.0.0:7700");
  EXPECT_EQ(site, " lab a ");
  EXPECT_EQ(connections, 2);
  EXPECT_TRUE(verbose);
  EXPECT_EQ(peers, (std::vector<std::string>{"z"}));  // replaced, not appended
  EXPECT_EQ(config, file);
}

TEST_F(ConfigFileTest, ErrorsNameTheFileAndLine) {
  std::string config;
  int connections = 4;
  bool version = false;
  auto parse = [&](const std::string& text) {
    ArgParser p("prog", "[options]", "test");
    p.ConfigFile("config", &config, "configuration file")
        .Option("db-connections", &connections, "N", "connections")
        .Flag("version", &version, "version")
        .CommandLineOnly({"version"});
    std::string file = Write(text);
    std::vector<std::string> args = {"--config=" + file};
    auto r = p.Parse(args);
    EXPECT_FALSE(r.ok());
    return std::make_pair(std::string(r.status().message()), file);
  };
  auto [unknown, f1] = parse("db-connections = 3\nlisten = x\n");
  EXPECT_EQ(unknown, f1 + ":2: unknown option 'listen' (see prog --help)");
  auto [bad_number, f2] = parse("\n# c\ndb-connections = many\n");
  EXPECT_EQ(bad_number, f2 + ":3: --db-connections: expected an integer, got 'many'");
  auto [no_equals, f3] = parse("db-connections 3\n");
  EXPECT_EQ(no_equals, f3 + ":1: expected 'option = value', got 'db-connections 3'");
  auto [twice, f4] = parse("db-connections = 3\ndb-connections = 5\n");
  EXPECT_EQ(twice, f4 + ":2: 'db-connections' is set twice (first on line 1)");
  auto [cli_only, f5] = parse("version = true\n");
  EXPECT_EQ(cli_only, f5 + ":1: option not allowed in a file: 'version' (see prog --help)");

  ArgParser p("prog", "[options]", "test");
  p.ConfigFile("config", &config, "configuration file");
  std::vector<std::string> args = {"--config", "/nonexistent/roar.conf"};
  auto r = p.Parse(args);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("cannot read configuration file '/nonexistent/roar.conf'"),
            std::string::npos)
      << r.status();
}

TEST_F(ConfigFileTest, ConfigTextReadsBackToTheSameValues) {
  std::string listen = "127.0.0.1:50051", site = " spaced ", db, config;
  double score = 0.125;
  bool verbose = true, version = false;
  std::vector<std::string> peers = {"a", "b"};
  ArgParser p("prog", "[options]", "test");
  p.ConfigFile("config", &config, "configuration file")
      .Option("listen", &listen, "ADDR", "gRPC listening address")
      .Option("site", &site, "NAME", "site")
      .Option("db", &db, "URI", "external database")
      .Option("min-score", &score, "X", "score")
      .Flag("verbose", &verbose, "verbose")
      .Option("peers", &peers, "A,B", "peers")
      .Flag("version", &version, "version")
      .CommandLineOnly({"version"});
  std::string text = p.ConfigText();
  EXPECT_NE(text.find("# gRPC listening address\nlisten = 127.0.0.1:50051\n"), std::string::npos)
      << text;
  EXPECT_NE(text.find("\ndb =\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("version"), std::string::npos) << text;
  EXPECT_EQ(text.find("config ="), std::string::npos) << text;

  listen = "changed", site = "changed", db = "changed", score = 9, verbose = false, peers = {};
  ASSERT_TRUE(p.ApplyConfig(text, "dump").ok());
  EXPECT_EQ(listen, "127.0.0.1:50051");
  EXPECT_EQ(site, " spaced ");
  EXPECT_EQ(db, "");
  EXPECT_DOUBLE_EQ(score, 0.125);
  EXPECT_TRUE(verbose);
  EXPECT_EQ(peers, (std::vector<std::string>{"a", "b"}));
}

}  // namespace
}  // namespace roar::cli
