// Tests of roar-server v0: health over real gRPC on loopback, start-up with
// its own embedded cluster, clean stop on SIGTERM/SIGINT, flags.
#include "roar/server/server.h"

#include <google/protobuf/descriptor.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <atomic>
#include <future>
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

// Sends `bytes` to `method` (full path) through a generic stub and returns the
// call's status; a server-streaming method is read to its end.
grpc::Status CallWithBytes(const std::shared_ptr<grpc::Channel>& channel, const std::string& method,
                           bool server_streaming, const std::string& bytes) {
  grpc::GenericStub stub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1), response;
  if (!server_streaming) {
    std::promise<grpc::Status> done;
    stub.UnaryCall(&context, method, grpc::StubOptions(), &request, &response,
                   [&](grpc::Status s) { done.set_value(std::move(s)); });
    return done.get_future().get();
  }
  grpc::CompletionQueue cq;
  auto call = stub.PrepareCall(&context, method, &cq);
  void* tag = nullptr;
  bool ok = false;
  auto step = [&](int want) {
    EXPECT_TRUE(cq.Next(&tag, &ok));
    EXPECT_EQ(tag, reinterpret_cast<void*>(want));
  };
  call->StartCall(reinterpret_cast<void*>(1));
  step(1);
  call->WriteLast(request, grpc::WriteOptions(), reinterpret_cast<void*>(2));
  step(2);
  while (true) {  // the stream ends at once; read whatever comes first
    call->Read(&response, reinterpret_cast<void*>(3));
    step(3);
    if (!ok) break;
  }
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(4));
  step(4);
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  return status;
}

// gRPC's typed handlers answer bytes that do not parse with UNIMPLEMENTED and
// no message; every method of every service is raw, so they get
// INVALID_ARGUMENT naming the message, and the server goes on serving.
TEST(Server, MalformedRequestBytesAreInvalidArgumentNamingTheMessage) {
  auto server = roar::testing::StartServer();
  ASSERT_NE(server, nullptr);
  auto channel = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
  // Field 1, length-delimited, says 5 bytes and has 2: no message parses it.
  const std::string truncated(
      "\x0a\x05"
      "ab",
      4);
  int methods = 0;
  for (const char* name :
       {"roar.v1.AffordanceService", "roar.v1.KnowledgeService", "roar.v1.LearnerService",
        "roar.v1.SiteService", "roar.v1.TokenService", "grpc.health.v1.Health"}) {
    const auto* service =
        google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(name);
    ASSERT_NE(service, nullptr) << name;
    for (int i = 0; i < service->method_count(); ++i) {
      const auto* method = service->method(i);
      const std::string path = "/" + service->full_name() + "/" + method->name();
      grpc::Status s = CallWithBytes(channel, path, method->server_streaming(), truncated);
      EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
          << path << ": " << s.error_message();
      EXPECT_NE(s.error_message().find(method->input_type()->full_name()), std::string::npos)
          << path << ": " << s.error_message();
      ++methods;
    }
  }
  EXPECT_GE(methods, 26);  // every method of the six services
  // A method the server does not serve is named in the answer.
  grpc::Status unknown = CallWithBytes(channel, "/roar.v1.NoSuchService/Call", false, "");
  EXPECT_EQ(unknown.error_code(), grpc::StatusCode::UNIMPLEMENTED);
  EXPECT_NE(unknown.error_message().find("/roar.v1.NoSuchService/Call"), std::string::npos)
      << unknown.error_message();
  // Well-formed bytes still get their answers.
  Client client(ClientOptions{.address = server->address()});
  auto health = client.Health("roar.v1.KnowledgeService");
  ROAR_ASSERT_OK(health);
  EXPECT_EQ(*health, ServingStatus::kServing);
  ROAR_EXPECT_OK(client.ListPredicates(v1::ListPredicatesRequest{}));
}

// --max-streams bounds WatchAffordances and Health/Watch together: one more
// is RESOURCE_EXHAUSTED naming the flag, and a slot comes back when a stream
// ends.
TEST(Server, OpenStreamsAreBoundedAndASlotComesBackWhenOneEnds) {
  auto options = roar::testing::ServerOptionsFor(roar::testing::FreshDatabase());
  options.max_streams = 3;
  auto started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  auto& server = *started;
  Client client(ClientOptions{.address = server->address()});
  v1::AffordanceChange hello;
  auto first = client.Watch(v1::WatchAffordancesRequest{});
  ASSERT_TRUE(first->Next(&hello));
  auto second = client.Watch(v1::WatchAffordancesRequest{});
  ASSERT_TRUE(second->Next(&hello));
  auto channel = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
  auto health = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext health_context;
  auto health_stream = health->Watch(&health_context, grpc::health::v1::HealthCheckRequest{});
  grpc::health::v1::HealthCheckResponse status;
  ASSERT_TRUE(health_stream->Read(&status));  // three open

  auto refused = client.Watch(v1::WatchAffordancesRequest{});
  EXPECT_FALSE(refused->Next(&hello));
  absl::Status why = refused->Finish();
  EXPECT_EQ(why.code(), absl::StatusCode::kResourceExhausted) << why;
  EXPECT_NE(why.message().find("--max-streams"), std::string::npos) << why;
  {
    grpc::ClientContext context;
    auto stream = health->Watch(&context, grpc::health::v1::HealthCheckRequest{});
    EXPECT_FALSE(stream->Read(&status));
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  }
  // Unary calls are not streams: still answered.
  ROAR_EXPECT_OK(client.Health());

  first->Cancel();
  EXPECT_FALSE(first->Next(&hello));
  std::unique_ptr<ChangeStream> again;
  EXPECT_TRUE(WaitFor([&] {  // the slot is released once gRPC is done with the stream
    again = client.Watch(v1::WatchAffordancesRequest{});
    if (again->Next(&hello)) return true;
    (void)again->Finish();
    return false;
  }));
  if (again) again->Cancel();
  second->Cancel();
  health_context.TryCancel();
  while (health_stream->Read(&status)) {
  }
  health_stream->Finish();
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
