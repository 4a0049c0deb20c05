// Keeps the read model current: LISTENs for the schema's change notifications
// on the background executor, loads what changed, swaps in a new snapshot and
// logs the changes. Survives database restarts (reconnects and reloads).
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "read/change_log.h"
#include "read/read_model.h"
#include "read/write_fence.h"

namespace boost::asio {
class io_context;
}

namespace roar::server {

// Tuning of the change feed.
struct ChangeFeedOptions {
  // How long to gather notifications before loading what they name.
  std::chrono::milliseconds coalesce{5};
  // Longest wait between reconnection attempts.
  std::chrono::milliseconds max_backoff{500};
  // Called on the feed's strand with the number of new-evidence
  // notifications (one per committed transaction and cell, or object for a
  // statement of over 10,000 rows) as they arrive
  // (e.g. to schedule retraining); may be empty.
  std::function<void(size_t)> on_evidence;
  // Read-your-writes marks of this server's writes (may be null).
  WriteFence* fence = nullptr;
  // Rebuild the whole snapshot on every change (a benchmark's baseline).
  bool full_rebuild = false;
};

class ChangeFeed {
 public:
  ChangeFeed(boost::asio::io_context& io, std::string conninfo, SnapshotHolder* holder,
             ChangeLog* log, ChangeFeedOptions options = {});
  ~ChangeFeed();

  // Connects, loads everything into the first snapshot (synchronously) and
  // starts listening. Fails if the database cannot be reached.
  absl::Status Start();
  // Stops listening (asynchronously, on the feed's strand).
  void Stop();
  // Whether the feed's connection is up.
  bool connected() const;
  // Backend process id of the feed's connection (0 when down).
  int backend_pid() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace roar::server
