// The ROAR server: PostgreSQL (embedded or external), schema migrations, and
// the gRPC services on one listening address.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/server/latency_histogram.h"
#include "roar/server/options.h"

namespace roar::server {

class EmbeddedPostgres;

// A running server. Start() returns once it accepts RPCs; the destructor
// shuts it down (and stops the embedded cluster it started).
class Server {
 public:
  static absl::StatusOr<std::unique_ptr<Server>> Start(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Health goes NOT_SERVING (the server and every service) and calls are
  // still accepted for `notice`, so that load balancers and clients polling
  // Check stop sending; then every stream (Health/Watch, WatchAffordances) is
  // told to end, new calls are refused, and the calls in flight get `grace`
  // to finish: the server stops as soon as none is left. Idempotent.
  void Shutdown(std::chrono::milliseconds grace = std::chrono::seconds(5),
                std::chrono::milliseconds notice = std::chrono::milliseconds(0));

  // The TCP port gRPC listens on.
  int port() const;
  // "127.0.0.1:PORT" style address clients can dial.
  std::string address() const;
  // Connection string of the database in use.
  const std::string& db_conninfo() const;
  // The embedded cluster, or nullptr with an external --db.
  EmbeddedPostgres* embedded_postgres();
  // The options it runs with.
  const ServerOptions& options() const;
  // Revision of the read model's current snapshot.
  uint64_t revision() const;
  // Whether the read model is connected to PostgreSQL (it serves either way).
  bool read_model_connected() const;
  // The metrics endpoint's port (0 without one).
  int metrics_port() const;
  // Commit -> served of the Observe calls it answered so far (the metric
  // roar_observe_served_seconds).
  LatencyHistogram write_served_latency() const;

 private:
  struct Impl;
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The version string logged and reported by --version.
const char* Version();

}  // namespace roar::server
