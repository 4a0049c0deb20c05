// Tests of roar-server v0: health over real gRPC on loopback, start-up with
// its own embedded cluster, clean stop on SIGTERM/SIGINT, flags.
#include "roar/server/server.h"

#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <atomic>
#include <mutex>
#include <regex>
#include <thread>
#include <vector>

#include "grpc/health/v1/health.grpc.pb.h"
#include "roar/client/client.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::RunCommand;
using roar::testing::ServerBinary;
using roar::testing::ServerProcess;
using roar::testing::TempDir;
using roar::testing::TestThread;
using roar::testing::WaitFor;

TEST(Server, AnswersHealthOverGrpc) {
  auto server = roar::testing::StartServer();
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  auto health = client.Health();
  ROAR_ASSERT_OK(health);
  EXPECT_EQ(*health, ServingStatus::kServing);
  server->Shutdown();
  ClientOptions once{
      .address = server->address(), .deadline = std::chrono::milliseconds(500), .max_attempts = 1};
  EXPECT_EQ(Client(once).Health().status().code(), absl::StatusCode::kUnavailable);
}

TEST(Server, HealthAnswersForTheServerAndEachService) {
  auto server = roar::testing::StartServer();
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  for (const char* service :
       {"", "roar.v1.AffordanceService", "roar.v1.KnowledgeService", "roar.v1.LearnerService",
        "roar.v1.SiteService", "roar.v1.TokenService"}) {
    auto health = client.Health(service);
    ASSERT_TRUE(health.ok()) << service << ": " << health.status();
    EXPECT_EQ(*health, ServingStatus::kServing) << service;
  }
  EXPECT_EQ(client.Health("roar.v1.NoSuchService").status().code(), absl::StatusCode::kNotFound);
}

// On Shutdown, Check says NOT_SERVING while calls are still accepted (the
// notice); a Watch stream hears it and is ended; the drain is over as soon
// as no call is in flight, long before its deadline.
TEST(Server, ADrainSaysNotServingBeforeRefusingAndEndsItsStreams) {
  auto server = roar::testing::StartServer();
  ASSERT_NE(server, nullptr);
  auto channel = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext watch_context;
  grpc::health::v1::HealthCheckRequest request;
  request.set_service("roar.v1.KnowledgeService");
  auto stream = stub->Watch(&watch_context, request);
  std::mutex mu;
  std::vector<int> heard;
  grpc::Status ended;
  std::atomic<bool> stream_over{false};
  TestThread watcher(
      [&] {
        grpc::health::v1::HealthCheckResponse r;
        while (stream->Read(&r)) {
          std::lock_guard lock(mu);
          heard.push_back(r.status());
        }
        ended = stream->Finish();
        stream_over = true;
      },
      [&] { watch_context.TryCancel(); });
  // The stream is open once it has said SERVING.
  ASSERT_TRUE(WaitFor(
      [&] {
        std::lock_guard lock(mu);
        return !heard.empty();
      },
      std::chrono::seconds(30)));

  std::atomic<bool> shut{false};
  TestThread stopper([&] {
    server->Shutdown(/*grace=*/std::chrono::minutes(10), /*notice=*/std::chrono::seconds(3));
    shut = true;
  });
  Client client(ClientOptions{.address = server->address(), .max_attempts = 1});
  // During the notice Check still answers, and says NOT_SERVING.
  bool saw_not_serving = false;
  for (int i = 0; i < 3000 && !shut && !saw_not_serving; ++i) {
    auto h = client.Health();
    if (h.ok() && *h == ServingStatus::kNotServing) saw_not_serving = true;
    if (!h.ok()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(saw_not_serving) << "Check never answered NOT_SERVING before calls were refused";
  ASSERT_TRUE(WaitFor([&] { return shut.load(); }, std::chrono::seconds(120)))
      << "the open Watch stream held the drain open";
  ASSERT_TRUE(WaitFor([&] { return stream_over.load(); }, std::chrono::seconds(30)));
  watcher.Join();
  ASSERT_GE(heard.size(), 2u);
  EXPECT_EQ(heard.front(), grpc::health::v1::HealthCheckResponse::SERVING);
  EXPECT_EQ(heard.back(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  EXPECT_TRUE(ended.ok()) << ended.error_message();
}

TEST(Server, AnUnusableListenAddressIsAClearError) {
  auto first = roar::testing::StartServer();
  ASSERT_NE(first, nullptr);
  auto options = roar::testing::ServerOptionsFor(first->db_conninfo());
  options.listen = first->address();  // taken
  auto second = Server::Start(options);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(second.status().message().find(first->address()), std::string::npos);
}

// The process starts its own embedded cluster, serves health, and on SIGTERM
// stops gRPC and the cluster, logging one line each for start and stop.
void StopsCleanlyOn(int sig) {
  TempDir dir;
  ServerProcess server({"--data-dir", (dir.path() / "data").string(), "--site", "lab-a"});
  ASSERT_GT(server.port(), 0);
  std::string log = server.process().Stderr();
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(log, m, std::regex("event=embedded_postgres_started.* pid=([0-9]+)")))
      << log;
  pid_t pg_pid = std::stoi(m[1]);
  EXPECT_NE(log.find("version="), std::string::npos);
  EXPECT_NE(log.find("site=lab-a"), std::string::npos);

  Client client(ClientOptions{.address = server.address()});
  auto health = client.Health();
  ROAR_ASSERT_OK(health);
  EXPECT_EQ(*health, ServingStatus::kServing);

  server.process().Signal(sig);
  auto code = server.process().Wait(std::chrono::seconds(60));
  ASSERT_TRUE(code.has_value()) << "roar-server did not stop";
  EXPECT_EQ(*code, 0) << server.process().Stderr();
  EXPECT_NE(server.process().Stderr().find("event=server_stopped"), std::string::npos);
  EXPECT_NE(::kill(pg_pid, 0), 0) << "the embedded cluster must be stopped with the server";
}

TEST(ServerProcess, StopsCleanlyOnSigterm) { StopsCleanlyOn(SIGTERM); }
TEST(ServerProcess, StopsCleanlyOnSigint) { StopsCleanlyOn(SIGINT); }

TEST(ServerProcess, RestartsOnItsExistingDataDirectory) {
  TempDir dir;
  std::string data = (dir.path() / "data").string();
  {
    ServerProcess first({"--data-dir", data});
    ASSERT_GT(first.port(), 0);
    first.process().Signal(SIGTERM);
    ASSERT_EQ(first.process().Wait(std::chrono::seconds(60)), 0);
  }
  ServerProcess second({"--data-dir", data});
  ASSERT_GT(second.port(), 0);
  EXPECT_EQ(second.process().Stderr().find("event=initdb"), std::string::npos)
      << "an existing cluster is reused";
  EXPECT_EQ(second.process().Stderr().find("event=migration_applied"), std::string::npos);
}

TEST(ServerProcess, HelpAndBadFlags) {
  auto help = RunCommand({ServerBinary(), "--help"});
  EXPECT_EQ(help.exit_code, 0);
  for (const char* flag : {"--listen", "--db", "--data-dir", "--site", "127.0.0.1:50051"}) {
    EXPECT_NE(help.out.find(flag), std::string::npos) << flag;
  }
  auto bad = RunCommand({ServerBinary(), "--lisen", "x"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("unknown option '--lisen'"), std::string::npos) << bad.err;
}

TEST(ServerProcess, AnUnreachableDatabaseIsReportedAndExitsNonZero) {
  auto r = RunCommand({ServerBinary(), "--listen", "127.0.0.1:0", "--db",
                       "host=/nonexistent-socket-dir dbname=roar connect_timeout=2"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("applying schema migrations"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace roar::server
