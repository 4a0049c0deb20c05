// Tests of the Prometheus endpoint: scraped over real HTTP from a real server
// after real RPCs, and parsed as the text exposition format.
#include <grpcpp/generic/async_generic_service.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <fstream>
#include <iostream>
#include <future>
#include <map>
#include <regex>
#include <sstream>

#include "roar/client/client.h"
#include "roar/server/server.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::FreshDatabase;
using roar::testing::HttpGet;
using roar::testing::ServerOptionsFor;

// Samples of the text format: "name{labels}" -> value. Every line must be a
// comment or a sample.
std::map<std::string, double> ParseSamples(const std::string& text) {
  std::map<std::string, double> out;
  std::istringstream in(text);
  std::string line;
  std::regex sample(R"(^([a-zA-Z_:][a-zA-Z0-9_:]*(\{[^}]*\})?) (\S+)$)");
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::smatch m;
    EXPECT_TRUE(std::regex_match(line, m, sample)) << "not a sample: " << line;
    if (!m.empty()) out[m[1]] = std::stod(m[3]);
  }
  return out;
}

TEST(ServerMetrics, CountsRpcsByMethodAndCodeAndReportsState) {
  auto options = ServerOptionsFor(FreshDatabase());
  options.metrics_listen = "127.0.0.1:0";
  // Learning on, but only jobs asked for; their worker hangs, so that a job
  // stays running until it is cancelled.
  options.learning.learners = {"ha"};
  options.learning.retrain_after_observations = 0;
  options.learning.retrain_after = std::chrono::seconds(0);
  options.learning.fault = TrainingFault::kHang;
  auto started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  auto& server = *started;
  ASSERT_GT(server->metrics_port(), 0);

  Client client(ClientOptions{.address = server->address(), .max_attempts = 1});
  v1::ObserveRequest req;
  auto* o = req.add_observations();
  o->set_object("knife");
  o->set_action("cut");
  o->set_role("with");
  o->set_score(1);
  o->set_source(v1::SOURCE_MANUAL);
  ROAR_ASSERT_OK(client.Observe(req));
  ASSERT_TRUE(roar::testing::WaitFor([&] { return client.GetAffordances("knife").ok(); }));
  // Counted when the feed covers the write (at once, unless a loaded machine
  // let the Observe answer at its bound first).
  ASSERT_TRUE(roar::testing::WaitFor([&] { return server->write_served_latency().count == 1; }));
  const std::string get = "method=\"/roar.v1.AffordanceService/GetAffordances\"";
  const std::string observe = "method=\"/roar.v1.KnowledgeService/Observe\"";
  int status = 0;
  // (Waiting for the read model may have met NOT_FOUND already.)
  double not_found_before =
      ParseSamples(HttpGet(server->metrics_port(), "/metrics",
                           &status))["roar_rpc_requests_total{code=\"NOT_FOUND\"," + get + "}"];
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(client.GetAffordances("unicorn").status().code(), absl::StatusCode::kNotFound);
  }
  v1::ObserveRequest bad;
  bad.add_observations()->set_object("knife");  // no action, role, source
  EXPECT_EQ(client.Observe(bad).status().code(), absl::StatusCode::kInvalidArgument);

  std::string text = HttpGet(server->metrics_port(), "/metrics", &status);
  ASSERT_EQ(status, 200) << text;
  auto samples = ParseSamples(text);
  EXPECT_EQ(samples["roar_rpc_requests_total{code=\"NOT_FOUND\"," + get + "}"],
            not_found_before + 3)
      << text;
  EXPECT_GE(samples["roar_rpc_requests_total{code=\"OK\"," + get + "}"], 1) << text;
  EXPECT_EQ(samples["roar_rpc_requests_total{code=\"OK\"," + observe + "}"], 1) << text;
  EXPECT_EQ(samples["roar_rpc_requests_total{code=\"INVALID_ARGUMENT\"," + observe + "}"], 1)
      << text;
  double get_count = samples["roar_rpc_latency_seconds_count{" + get + "}"];
  EXPECT_EQ(get_count, samples["roar_rpc_requests_total{code=\"NOT_FOUND\"," + get + "}"] +
                           samples["roar_rpc_requests_total{code=\"OK\"," + get + "}"]);
  EXPECT_EQ(samples["roar_rpc_latency_seconds_bucket{" + get + ",le=\"+Inf\"}"], get_count);
  EXPECT_GT(samples["roar_rpc_latency_seconds_sum{" + get + "}"], 0);

  EXPECT_EQ(samples["roar_snapshot_revision"], static_cast<double>(server->revision()));
  EXPECT_EQ(samples["roar_snapshot_objects"], 1);
  EXPECT_EQ(samples["roar_read_model_connected"], 1);
  EXPECT_EQ(samples["roar_active_model_version"], 0);
  EXPECT_GE(samples["roar_snapshot_age_seconds"], 0);
  EXPECT_NE(text.find("# TYPE roar_replication_lag_bytes gauge"), std::string::npos) << text;
  EXPECT_NE(text.find("# TYPE roar_rpc_latency_seconds histogram"), std::string::npos) << text;
  // The acknowledged Observe's commit -> served time, also through the API.
  EXPECT_NE(text.find("# TYPE roar_observe_served_seconds histogram"), std::string::npos) << text;
  EXPECT_EQ(samples["roar_observe_served_seconds_count"], 1) << text;
  EXPECT_EQ(samples["roar_observe_served_seconds_bucket{le=\"+Inf\"}"], 1) << text;
  EXPECT_EQ(server->write_served_latency().count, 1u);

  // Training jobs by state: one running, one queued behind it, then none.
  const std::string running = "roar_training_jobs{state=\"running\"}";
  const std::string queued = "roar_training_jobs{state=\"queued\"}";
  ASSERT_TRUE(samples.contains(running)) << text;
  ASSERT_TRUE(samples.contains(queued)) << text;
  EXPECT_EQ(samples[running], 0);
  EXPECT_EQ(samples[queued], 0);
  auto jobs = [&] {
    auto s = ParseSamples(HttpGet(server->metrics_port(), "/metrics", &status));
    return std::pair{s[running], s[queued]};
  };
  v1::StartTrainingRequest train;
  train.set_learner("ha");
  auto first = client.StartTraining(train);
  ROAR_ASSERT_OK(first);
  auto second = client.StartTraining(train);
  ROAR_ASSERT_OK(second);
  EXPECT_TRUE(roar::testing::WaitFor([&] {
    return jobs() == std::pair{1.0, 1.0};
  })) << "running, queued: "
      << jobs().first << ", " << jobs().second;
  ROAR_ASSERT_OK(client.CancelJob(second->job_id()));
  ROAR_ASSERT_OK(client.CancelJob(first->job_id()));
  EXPECT_TRUE(roar::testing::WaitFor([&] {
    return jobs() == std::pair{0.0, 0.0};
  })) << "running, queued: "
      << jobs().first << ", " << jobs().second;
}

// The resident set of this process, in MiB (/proc/self/status VmRSS).
double ResidentMiB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0;
}

// Calls `method` with an empty request through a generic stub; its status code.
grpc::StatusCode CallByName(grpc::GenericStub& stub, const std::string& method) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  grpc::Slice empty("");  // an empty message (a ByteBuffer without slices is none)
  grpc::ByteBuffer request(&empty, 1), response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, method, grpc::StubOptions(), &request, &response,
                 [&](grpc::Status s) { done.set_value(std::move(s)); });
  return done.get_future().get().error_code();
}

TEST(ServerMetrics, UnknownMethodsShareOneLabelSoCallersCannotGrowTheMetricsOrTheMemory) {
  roar::testing::TempDir dir;
  auto options = ServerOptionsFor(FreshDatabase());
  options.metrics_listen = "127.0.0.1:0";
  options.auth = AuthMode::kAll;  // unknown methods need no token to be refused
  options.admin_token_file = dir.path() / "admin.token";
  auto started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  auto& server = *started;
  auto channel = grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  // Served methods keep their own labels, whatever the answer.
  const std::string get = "/roar.v1.AffordanceService/GetAffordances";
  ASSERT_EQ(CallByName(stub, get), grpc::StatusCode::UNAUTHENTICATED);
  ASSERT_EQ(CallByName(stub, "/grpc.health.v1.Health/Check"), grpc::StatusCode::OK);
  // Unknown calls first (the "unknown" series then exist in `before`, and
  // gRPC's and the allocator's pools have grown to their working size).
  constexpr int kWarmUp = 2000;
  auto call_unknown = [&](int i) {
    const std::string method = i % 2 == 0 ? "/roar.v1.Probe" + std::to_string(i) + "/Call"
                                          : "/roar.v1.AffordanceService/Probe" + std::to_string(i);
    return CallByName(stub, method);
  };
  for (int i = 0; i < kWarmUp; ++i) ASSERT_EQ(call_unknown(i), grpc::StatusCode::UNIMPLEMENTED);
  int status = 0;
  const std::string before = HttpGet(server->metrics_port(), "/metrics", &status);
  ASSERT_EQ(status, 200);
  const double rss_before = ResidentMiB();

  // Distinct names in unknown services and unknown names in a served one.
  constexpr int kCalls = 20000;
  for (int i = kWarmUp; i < kWarmUp + kCalls; ++i) {
    ASSERT_EQ(call_unknown(i), grpc::StatusCode::UNIMPLEMENTED) << i;
  }
  const double rss_after = ResidentMiB();
  // The bound: 8 MiB for 20,000 calls (400 bytes a call; the process holds
  // the client too). Labels keyed on the called name took 171 MiB.
  EXPECT_LT(rss_after - rss_before, 8.0) << "RSS " << rss_before << " -> " << rss_after << " MiB";
  std::cout << "RSS over " << kCalls << " unknown-method calls: " << rss_before << " -> "
            << rss_after << " MiB\n";
  const std::string after = HttpGet(server->metrics_port(), "/metrics", &status);
  ASSERT_EQ(status, 200);
  auto samples = ParseSamples(after);
  const std::string unknown = "method=\"unknown\"";
  EXPECT_EQ(samples["roar_rpc_requests_total{code=\"UNIMPLEMENTED\"," + unknown + "}"],
            kWarmUp + kCalls)
      << after;
  EXPECT_EQ(samples["roar_rpc_latency_seconds_count{" + unknown + "}"], kWarmUp + kCalls);
  EXPECT_EQ(samples["roar_rpc_requests_total{code=\"UNAUTHENTICATED\",method=\"" + get + "\"}"], 1)
      << after;
  EXPECT_EQ(samples["roar_rpc_requests_total{code=\"OK\",method=\"/grpc.health.v1.Health/Check\"}"],
            1)
      << after;
  EXPECT_EQ(after.find("Probe"), std::string::npos) << "a called name became a label";
  // Flat: only the counters' digits may grow (and the state gauges change).
  EXPECT_LE(after.size(), before.size() + 256) << "before:\n" << before << "\nafter:\n" << after;
}

TEST(ServerMetrics, ATakenMetricsPortIsAClearError) {
  auto options = ServerOptionsFor(FreshDatabase());
  options.metrics_listen = "127.0.0.1:0";
  auto first = Server::Start(options);
  ROAR_ASSERT_OK(first);
  options.metrics_listen = "127.0.0.1:" + std::to_string((*first)->metrics_port());
  auto second = Server::Start(options);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.status().message().find("--metrics-listen"), std::string::npos)
      << second.status();
}

// A generic service given in the options (a benchmark's baseline) answers
// the methods ROAR does not serve; ROAR's own methods stay ROAR's. (gRPC
// keeps one generic service per server: one registered beside the server's
// own refusal of unknown methods was dropped.)
TEST(ServerMetrics, AGenericServiceInTheOptionsAnswersUnknownMethods) {
  class Answer final : public grpc::CallbackGenericService {
    grpc::ServerGenericBidiReactor* CreateReactor(grpc::GenericCallbackServerContext*) override {
      class Reactor final : public grpc::ServerGenericBidiReactor {
       public:
        Reactor() { Finish(grpc::Status(grpc::StatusCode::ALREADY_EXISTS, "answered")); }
        void OnDone() override { delete this; }
      };
      return new Reactor;
    }
  } answer;
  auto options = ServerOptionsFor(FreshDatabase());
  options.generic_service = &answer;
  auto started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  auto channel = grpc::CreateChannel((*started)->address(), grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  EXPECT_EQ(CallByName(stub, "/bench.Echo/Get"), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_EQ(CallByName(stub, "/grpc.health.v1.Health/Check"), grpc::StatusCode::OK);
  (*started)->Shutdown();
}

}  // namespace
}  // namespace roar::server
