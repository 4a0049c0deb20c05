// Prometheus metrics: prometheus-cpp's registry and HTTP exposer, a gRPC
// interceptor for the RPCs, and a collectable for the state at scrape time.
#include "rpc/metrics.h"

#include <google/protobuf/descriptor.h>
#include <grpcpp/grpcpp.h>
#include <prometheus/collectable.h>
#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/family.h>
#include <prometheus/histogram.h>
#include <prometheus/metric_family.h>
#include <prometheus/registry.h>

#include <array>
#include <chrono>
#include <limits>
#include <mutex>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"

namespace roar::server {
namespace {

// gRPC status code names, as grpc-go and the Prometheus gRPC exporters spell them.
constexpr std::array<const char*, 17> kCodeNames = {
    "OK",          "CANCELLED",         "UNKNOWN",          "INVALID_ARGUMENT",
    "DEADLINE_EXCEEDED", "NOT_FOUND",    "ALREADY_EXISTS",   "PERMISSION_DENIED",
    "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION", "ABORTED",  "OUT_OF_RANGE",
    "UNIMPLEMENTED", "INTERNAL",        "UNAVAILABLE",      "DATA_LOSS",
    "UNAUTHENTICATED"};

// The method label of every call to a method the server does not serve.
constexpr char kUnknownMethod[] = "unknown";

// The methods of gRPC's own services that the server registers (the default
// health service and reflection), which are not in our descriptor pool.
constexpr std::array<const char*, 3> kGrpcMethods = {
    "/grpc.health.v1.Health/Check", "/grpc.health.v1.Health/Watch",
    "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo"};

// Seconds: 50 µs to 10 s.
const prometheus::Histogram::BucketBoundaries kLatencyBuckets = {
    0.00005, 0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01,
    0.025,   0.05,   0.1,     0.25,   0.5,   1,      2.5,   5,     10};

prometheus::MetricFamily Gauge(const std::string& name, const std::string& help,
                               std::vector<std::pair<prometheus::ClientMetric::Label, double>>
                                   samples) {
  prometheus::MetricFamily f;
  f.name = name;
  f.help = help;
  f.type = prometheus::MetricType::Gauge;
  for (auto& [label, value] : samples) {
    prometheus::ClientMetric m;
    if (!label.name.empty()) m.label.push_back(label);
    m.gauge.value = value;
    f.metric.push_back(std::move(m));
  }
  return f;
}

prometheus::MetricFamily CounterOf(const std::string& name, const std::string& help,
                                   double value) {
  prometheus::MetricFamily f;
  f.name = name;
  f.help = help;
  f.type = prometheus::MetricType::Counter;
  prometheus::ClientMetric m;
  m.counter.value = value;
  f.metric.push_back(std::move(m));
  return f;
}

prometheus::MetricFamily HistogramOf(const std::string& name, const std::string& help,
                                     const LatencyHistogram& h) {
  prometheus::MetricFamily f;
  f.name = name;
  f.help = help;
  f.type = prometheus::MetricType::Histogram;
  prometheus::ClientMetric m;
  m.histogram.sample_count = h.count;
  m.histogram.sample_sum = h.sum;
  uint64_t cumulative = 0;
  for (size_t i = 0; i < h.bounds.size(); ++i) {
    cumulative += h.counts[i];
    m.histogram.bucket.push_back({cumulative, h.bounds[i]});
  }
  m.histogram.bucket.push_back({h.count, std::numeric_limits<double>::infinity()});
  f.metric.push_back(std::move(m));
  return f;
}

std::vector<std::pair<prometheus::ClientMetric::Label, double>> One(double value) {
  return {{prometheus::ClientMetric::Label{}, value}};
}

class StateCollector : public prometheus::Collectable {
 public:
  explicit StateCollector(std::function<ServerState()> state) : state_(std::move(state)) {}
  std::vector<prometheus::MetricFamily> Collect() const override {
    ServerState s = state_();
    std::vector<prometheus::MetricFamily> out;
    out.push_back(Gauge("roar_snapshot_revision", "Revision of the read model's snapshot.",
                        One(static_cast<double>(s.revision))));
    out.push_back(Gauge("roar_snapshot_age_seconds",
                        "Seconds since the read model's snapshot last changed.",
                        One(s.snapshot_age_seconds)));
    out.push_back(Gauge("roar_snapshot_objects", "Objects in the read model.",
                        One(static_cast<double>(s.objects))));
    out.push_back(Gauge("roar_read_model_connected",
                        "1 while the change feed is connected to PostgreSQL.",
                        One(s.read_model_connected ? 1 : 0)));
    out.push_back(Gauge("roar_database_up",
                        "1 while the server's database answers (the supervisor's last probe).",
                        One(s.database_up ? 1 : 0)));
    out.push_back(CounterOf("roar_database_outages_total",
                            "Times the database stopped answering after it had answered.",
                            static_cast<double>(s.database_outages)));
    out.push_back(CounterOf("roar_embedded_postgres_restarts_total",
                            "Restarts of the embedded PostgreSQL after its postmaster died.",
                            static_cast<double>(s.embedded_postgres_restarts)));
    out.push_back(CounterOf("roar_observe_retries_total",
                            "Observe attempts made again while the database could not be reached "
                            "(--write-retry).",
                            static_cast<double>(s.observe_retries)));
    out.push_back(CounterOf("roar_observe_unserved_total",
                            "Observe answers sent when the read-your-writes bound passed before "
                            "this server served the write (committed; served once the read model "
                            "catches up).",
                            static_cast<double>(s.observe_unserved)));
    out.push_back(HistogramOf("roar_observe_served_seconds",
                              "Time from an Observe's commit to this server serving it (the "
                              "read-your-writes wait); a write answered at the bound counts the "
                              "time it waited.",
                              s.observe_served));
    out.push_back(Gauge("roar_active_model_version",
                        "Version of the model whose predictions are served (0: none).",
                        One(static_cast<double>(s.active_model_version))));
    std::vector<std::pair<prometheus::ClientMetric::Label, double>> jobs;
    for (const auto& [state, n] : s.jobs) jobs.push_back({{"state", state}, n});
    out.push_back(Gauge("roar_training_jobs", "Training jobs by state.", std::move(jobs)));
    std::vector<std::pair<prometheus::ClientMetric::Label, double>> bytes, seconds, enabled,
        stopped;
    for (const auto& p : s.peers) {
      bytes.push_back({{"peer", p.name}, p.lag_bytes});
      seconds.push_back({{"peer", p.name}, p.lag_seconds});
      enabled.push_back({{"peer", p.name}, p.enabled ? 1.0 : 0.0});
      stopped.push_back({{"peer", p.name}, p.stopped ? 1.0 : 0.0});
    }
    out.push_back(Gauge("roar_replication_lag_bytes",
                        "WAL not yet received from each peer site (-1: unknown).", std::move(bytes)));
    out.push_back(Gauge("roar_replication_lag_seconds",
                        "Seconds since each peer site's last replication message (-1: unknown).",
                        std::move(seconds)));
    out.push_back(Gauge("roar_replication_enabled",
                        "1 while the subscription to a peer site is enabled.", std::move(enabled)));
    out.push_back(Gauge("roar_replication_stopped",
                        "1 while the subscription to a peer site is stopped on a row it could not "
                        "apply (roar sites resume NAME).",
                        std::move(stopped)));
    out.push_back(Gauge("roar_predicate_conflicts",
                        "Peers' predicate definitions not taken because this site holds another.",
                        One(s.predicate_conflicts)));
    return out;
  }

 private:
  std::function<ServerState()> state_;
};

}  // namespace

struct Metrics::Impl {
  std::shared_ptr<prometheus::Registry> registry = std::make_shared<prometheus::Registry>();
  std::unique_ptr<prometheus::Exposer> exposer;
  std::shared_ptr<StateCollector> state;
  prometheus::Family<prometheus::Counter>* requests = nullptr;
  prometheus::Family<prometheus::Histogram>* latency = nullptr;

  // The metrics of one method, made on its first call.
  struct Method {
    prometheus::Histogram* latency;
    std::array<prometheus::Counter*, kCodeNames.size()> by_code{};
  };
  // The full method names counted by name; set before the server starts and
  // then only read.
  absl::flat_hash_set<std::string> known;
  std::mutex mu;
  absl::flat_hash_map<std::string, std::unique_ptr<Method>> methods;

  // The label of a called method: its name if the server serves it.
  std::string Label(const char* method) const {
    return method != nullptr && known.contains(method) ? method : kUnknownMethod;
  }

  void Record(const std::string& method, int code, double seconds) {
    if (code < 0 || code >= static_cast<int>(kCodeNames.size())) code = 2;  // UNKNOWN
    std::lock_guard<std::mutex> lock(mu);
    auto& m = methods[method];
    if (!m) {
      m = std::make_unique<Method>();
      m->latency = &latency->Add({{"method", method}}, kLatencyBuckets);
    }
    if (m->by_code[code] == nullptr) {
      m->by_code[code] = &requests->Add({{"method", method}, {"code", kCodeNames[code]}});
    }
    m->by_code[code]->Increment();
    m->latency->Observe(seconds);
  }
};

namespace {

class RpcInterceptor : public grpc::experimental::Interceptor {
 public:
  RpcInterceptor(Metrics::Impl* impl, const char* method)
      : impl_(impl), method_(impl->Label(method)), start_(std::chrono::steady_clock::now()) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_STATUS)) {
      double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      impl_->Record(method_, methods->GetSendStatus().error_code(), seconds);
    }
    methods->Proceed();
  }

 private:
  Metrics::Impl* impl_;
  std::string method_;
  std::chrono::steady_clock::time_point start_;
};

class RpcInterceptorFactory : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit RpcInterceptorFactory(Metrics::Impl* impl) : impl_(impl) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new RpcInterceptor(impl_, info->method());
  }

 private:
  Metrics::Impl* impl_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<Metrics>> Metrics::Start(const std::string& listen,
                                                        std::function<ServerState()> state) {
  auto impl = std::make_unique<Impl>();
  impl->requests = &prometheus::BuildCounter()
                        .Name("roar_rpc_requests_total")
                        .Help("RPCs answered, by method and status code.")
                        .Register(*impl->registry);
  impl->latency = &prometheus::BuildHistogram()
                       .Name("roar_rpc_latency_seconds")
                       .Help("Time from an RPC's arrival to its status, by method.")
                       .Register(*impl->registry);
  try {
    impl->exposer = std::make_unique<prometheus::Exposer>(listen, /*num_threads=*/1);
  } catch (const std::exception& e) {
    return absl::UnavailableError(
        absl::StrCat("--metrics-listen: cannot listen on '", listen, "': ", e.what()));
  }
  impl->exposer->RegisterCollectable(impl->registry);
  impl->state = std::make_shared<StateCollector>(std::move(state));
  impl->exposer->RegisterCollectable(impl->state);
  return std::unique_ptr<Metrics>(new Metrics(std::move(impl)));
}

Metrics::Metrics(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Metrics::~Metrics() = default;

int Metrics::port() const {
  auto ports = impl_->exposer->GetListeningPorts();
  return ports.empty() ? 0 : ports.front();
}

absl::StatusOr<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
Metrics::InterceptorFactory(const std::vector<std::string>& services) {
  const auto* pool = google::protobuf::DescriptorPool::generated_pool();
  for (const std::string& name : services) {
    const google::protobuf::ServiceDescriptor* service = pool->FindServiceByName(name);
    if (service == nullptr) {
      return absl::InternalError(
          absl::StrCat("metrics: service '", name, "' is not in the generated descriptor pool"));
    }
    for (int i = 0; i < service->method_count(); ++i) {
      impl_->known.insert(absl::StrCat("/", name, "/", service->method(i)->name()));
    }
  }
  for (const char* method : kGrpcMethods) impl_->known.insert(method);
  return std::make_unique<RpcInterceptorFactory>(impl_.get());
}

}  // namespace roar::server
