// The ROAR server: PostgreSQL (embedded or external), schema migrations, and
// the gRPC services on one listening address.
#pragma once

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace roar::server {

class EmbeddedPostgres;

// Everything roar-server can be configured with.
struct ServerOptions {
  // gRPC listening address; port 0 picks a free port (see Server::port()).
  std::string listen = "127.0.0.1:50051";
  // libpq connection string or URI of an external PostgreSQL; empty: start
  // an embedded cluster in data_dir.
  std::string db;
  // Data directory of the embedded cluster (empty: DefaultDataDir()).
  std::filesystem::path data_dir;
  // fsync for the embedded cluster (tests turn it off).
  bool durable = true;
  // If set, a fresh embedded data directory is copied from this template.
  std::filesystem::path pg_template_dir;
  // This site's name; every local observation carries it.
  std::string site = "local";
};

// A running server. Start() returns once it accepts RPCs; the destructor
// shuts it down (and stops the embedded cluster it started).
class Server {
 public:
  static absl::StatusOr<std::unique_ptr<Server>> Start(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Health goes NOT_SERVING, in-flight calls get until `deadline` to finish,
  // then the server stops. Idempotent.
  void Shutdown(std::chrono::milliseconds grace = std::chrono::seconds(5));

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

 private:
  struct Impl;
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The version string logged and reported by --version.
const char* Version();

}  // namespace roar::server
