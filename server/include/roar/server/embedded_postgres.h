// An embedded PostgreSQL cluster: initdb in a directory, start listening on a
// private unix socket, wait until it accepts connections, stop it cleanly.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace roar::server {

// How to create and run an embedded cluster.
struct EmbeddedPostgresOptions {
  // Data directory; created (with its parents) if missing, reused if it holds
  // a cluster already. Required.
  std::filesystem::path data_dir;
  // Directory of initdb/postgres; empty: $ROAR_PG_BINDIR, then the newest
  // /usr/lib/postgresql/*/bin, then $PATH.
  std::string bin_dir;
  // Database created after start if missing ("" creates none).
  std::string database = "roar";
  // TCP port on 127.0.0.1; 0 (default) listens on the unix socket only.
  int tcp_port = 0;
  // Extra listen addresses when tcp_port is set (default loopback only).
  std::string listen_addresses = "127.0.0.1";
  // fsync and synchronous commit; tests turn them off for speed.
  bool durable = true;
  // Extra pg_hba.conf lines for the replication role roar_replication (e.g.
  // to let peers in from other hosts, to `database` only); written at every
  // start, before the initdb defaults, within ReplicationRoleHbaLines.
  std::vector<std::string> hba_lines;
  // Extra server settings passed as `-c name=value`.
  std::vector<std::pair<std::string, std::string>> settings;
  // How long to wait for the server to accept connections.
  std::chrono::milliseconds start_timeout{60000};
  // If set and data_dir holds no cluster yet, copy this initialised data
  // directory instead of running initdb (tests use it to skip initdb).
  std::filesystem::path template_dir;
};

// The pg_hba.conf lines of the peers' role roar_replication: logical
// replication into `database` only, by password (from loopback, and from
// where the `allow` lines say); no physical replication (pg_basebackup), no
// other database, no unix socket.
std::vector<std::string> ReplicationRoleHbaLines(const std::string& database,
                                                 const std::vector<std::string>& allow);

// One running (or stopped) embedded cluster. Not thread-safe (but pid() may be
// read from any thread); the destructor
// stops a running cluster. When the caller is root, initdb and postgres run as
// the `postgres` system user and every directory on the way to the data
// directory must be searchable by that user.
class EmbeddedPostgres {
 public:
  // Creates (initdb) or reuses the cluster in options.data_dir and starts it.
  static absl::StatusOr<std::unique_ptr<EmbeddedPostgres>> Start(EmbeddedPostgresOptions options);

  // Runs initdb into options.data_dir without starting a server (used to
  // prepare templates). Fails if the directory already holds a cluster.
  static absl::Status InitDataDir(const EmbeddedPostgresOptions& options);

  ~EmbeddedPostgres();
  EmbeddedPostgres(const EmbeddedPostgres&) = delete;
  EmbeddedPostgres& operator=(const EmbeddedPostgres&) = delete;

  // Stops the server (fast shutdown: open transactions are rolled back,
  // committed data is kept). Idempotent.
  absl::Status Stop(std::chrono::milliseconds timeout = std::chrono::seconds(30));
  // Starts the server again after Stop() or Kill(), same data directory.
  absl::Status Restart();
  // Kills the server and all its backends with SIGKILL (fault tests).
  void Kill();
  // After the postmaster died: ends the backends it left (SIGKILL to its
  // process group, which holds only this cluster's processes), which would
  // otherwise keep its shared memory, and so a restart, waiting until they
  // notice.
  void KillOrphans();

  // Whether the postmaster process is alive.
  bool running() const;
  // libpq connection string for a database of this cluster.
  std::string conninfo(const std::string& database) const;
  // Connection string for options.database.
  std::string conninfo() const { return conninfo(options_.database); }
  // libpq URI (postgresql://...) for options.database, usable by psql.
  std::string uri() const;
  // The unix-socket directory (short, private to this cluster).
  const std::string& socket_dir() const { return socket_dir_; }
  // Port number of the socket (and of TCP when enabled).
  int port() const { return port_; }
  const std::filesystem::path& data_dir() const { return options_.data_dir; }
  // Where the server writes its log.
  std::filesystem::path log_file() const;
  // The last `lines` lines of the server log.
  std::string LogTail(int lines = 20) const;
  // Process id of the postmaster (0 when stopped).
  pid_t pid() const { return pid_; }
  // The binary directory in use.
  const std::string& bin_dir() const { return bin_dir_; }

 private:
  explicit EmbeddedPostgres(EmbeddedPostgresOptions options);
  absl::Status Launch();
  absl::Status WaitReady();
  absl::Status EnsureDatabase();

  EmbeddedPostgresOptions options_;
  std::string bin_dir_;
  std::string socket_dir_;
  int port_ = 5432;
  std::atomic<pid_t> pid_{0};
};

// The default data directory of roar-server: /var/lib/roar/data for root,
// $XDG_DATA_HOME/roar/data (or ~/.local/share/roar/data) otherwise.
std::filesystem::path DefaultDataDir();

}  // namespace roar::server
