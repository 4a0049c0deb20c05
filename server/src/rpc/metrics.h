// Operational metrics in the Prometheus text format over HTTP: per-RPC
// request counts by status code and latency histograms (from a gRPC server
// interceptor), and the server's state read at each scrape.
#pragma once

#include <grpcpp/support/server_interceptor.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/server/latency_histogram.h"

namespace roar::server {

// What a scrape reports besides the RPCs; filled by the server on demand.
struct ServerState {
  uint64_t revision = 0;
  double snapshot_age_seconds = 0;
  uint64_t objects = 0;
  int64_t active_model_version = 0;
  bool read_model_connected = false;
  // The database supervisor's view (supervisor.h).
  bool database_up = true;
  uint64_t database_outages = 0, embedded_postgres_restarts = 0;
  // Observe attempts made again while the database could not be reached.
  uint64_t observe_retries = 0;
  uint64_t observe_unserved = 0;
  // Commit -> served of this server's writes (write_fence.h).
  LatencyHistogram observe_served;
  // Training jobs by state ("running", "queued", ...), when known.
  std::vector<std::pair<std::string, double>> jobs;
  struct Peer {
    std::string name;
    double lag_bytes = -1;    // -1: unknown
    double lag_seconds = -1;  // since its last message; -1: unknown
    bool enabled = false;
    // Stopped on a row it could not apply (sites.h).
    bool stopped = false;
  };
  std::vector<Peer> peers;
  // Peers' predicate definitions not taken for another held here.
  double predicate_conflicts = 0;
};

class Metrics {
 public:
  // Serves GET /metrics on `listen` (HOST:PORT; port 0 picks a free one).
  // `state` is called on the HTTP thread at each scrape.
  static absl::StatusOr<std::unique_ptr<Metrics>> Start(const std::string& listen,
                                                        std::function<ServerState()> state);
  ~Metrics();
  int port() const;
  // An interceptor factory for the gRPC builder; every RPC it sees is counted.
  // `services` are the full names of the protobuf services the server
  // registers (gRPC's health and reflection services are known already):
  // their methods are counted by name, any other called method name under
  // method="unknown", so that callers cannot grow the label set. INTERNAL
  // if a service is not in the generated descriptor pool.
  absl::StatusOr<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
  InterceptorFactory(const std::vector<std::string>& services);

  struct Impl;

 private:
  explicit Metrics(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace roar::server
