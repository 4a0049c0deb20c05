// Supervision of the database the server writes to: a thread that probes it,
// restarts an embedded cluster whose postmaster died (reaping it first) with
// back-off, and reports every change of availability, so that writes resume
// by themselves and health tells the truth meanwhile.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "roar/server/embedded_postgres.h"

namespace roar::server {

struct SupervisorOptions {
  // How often the database is probed (PQping) and the postmaster checked.
  std::chrono::milliseconds period{250};
  // Back-off between restart attempts of the embedded cluster: it starts at
  // `first_backoff` and doubles after each failed attempt up to `max_backoff`.
  std::chrono::milliseconds first_backoff{250};
  std::chrono::milliseconds max_backoff{10000};
};

class DatabaseSupervisor {
 public:
  // `pg` (null with --db) is restarted when its postmaster dies; the caller
  // keeps it alive and calls nothing else on it until Stop() returns.
  // `on_change(up)` runs on the supervisor's thread at every change of
  // availability (and not for the first probe, which the caller assumes up).
  DatabaseSupervisor(std::string conninfo, EmbeddedPostgres* pg,
                     std::function<void(bool up)> on_change, SupervisorOptions options = {});
  ~DatabaseSupervisor();
  DatabaseSupervisor(const DatabaseSupervisor&) = delete;
  DatabaseSupervisor& operator=(const DatabaseSupervisor&) = delete;

  void Start();
  // Ends the thread (idempotent); an attempt in progress finishes first.
  void Stop();

  // Whether the last probe reached the database.
  bool up() const { return up_; }
  // Restarts of the embedded cluster that succeeded, and outages seen (a
  // probe failing after one succeeded).
  uint64_t restarts() const { return restarts_; }
  uint64_t outages() const { return outages_; }

 private:
  void Run();
  // One look: reap and restart a dead postmaster when due; probe.
  void Tick();
  // Records availability; logs and calls on_change when it changed.
  void Report(bool up);

  const std::string conninfo_;
  EmbeddedPostgres* const pg_;
  const std::function<void(bool)> on_change_;
  const SupervisorOptions options_;

  std::atomic<bool> up_{true};
  std::atomic<uint64_t> restarts_{0}, outages_{0};
  bool postmaster_dead_ = false;
  std::chrono::milliseconds backoff_{0};
  std::chrono::steady_clock::time_point next_attempt_{};

  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace roar::server
