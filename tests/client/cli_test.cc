// Tests of the roar command-line client against a real server.
#include "roar_testing.h"

namespace roar {
namespace {
using roar::testing::CliBinary;
using roar::testing::RunCommand;

TEST(Cli, HealthPrintsServingAndJson) {
  auto server = roar::testing::StartServer();
  ASSERT_NE(server, nullptr);
  auto plain = RunCommand({CliBinary(), "--server", server->address(), "health"});
  EXPECT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_NE(plain.out.find("SERVING"), std::string::npos);
  // Global options are accepted after the command too.
  auto json = RunCommand({CliBinary(), "health", "--json", "--server", server->address()});
  EXPECT_EQ(json.exit_code, 0) << json.err;
  EXPECT_NE(json.out.find("\"status\":\"SERVING\""), std::string::npos) << json.out;
}

TEST(Cli, UnreachableServerAndUsageErrorsHaveTheirOwnExitCodes) {
  auto down = RunCommand({CliBinary(), "--server", "127.0.0.1:1", "--timeout-ms", "300", "health"});
  EXPECT_EQ(down.exit_code, 4) << down.err;
  EXPECT_NE(down.err.find("127.0.0.1:1"), std::string::npos) << down.err;
  auto unknown = RunCommand({CliBinary(), "frobnicate"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("unknown command 'frobnicate'"), std::string::npos);
  auto help = RunCommand({CliBinary(), "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("health"), std::string::npos);
}

}  // namespace
}  // namespace roar
