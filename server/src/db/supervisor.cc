// The database supervisor (supervisor.h).
#include "db/supervisor.h"

#include <libpq-fe.h>

#include <algorithm>
#include <utility>

#include "roar/common/log.h"

namespace roar::server {

DatabaseSupervisor::DatabaseSupervisor(std::string conninfo, EmbeddedPostgres* pg,
                                       std::function<void(bool)> on_change,
                                       SupervisorOptions options)
    : conninfo_(std::move(conninfo)),
      pg_(pg),
      on_change_(std::move(on_change)),
      options_(options) {}

DatabaseSupervisor::~DatabaseSupervisor() { Stop(); }

void DatabaseSupervisor::Start() {
  if (thread_.joinable()) return;
  thread_ = std::thread([this] { Run(); });
}

void DatabaseSupervisor::Stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void DatabaseSupervisor::Run() {
  std::unique_lock lock(mu_);
  while (!stop_) {
    lock.unlock();
    Tick();
    lock.lock();
    cv_.wait_for(lock, options_.period, [this] { return stop_; });
  }
}

void DatabaseSupervisor::Tick() {
  const auto now = std::chrono::steady_clock::now();
  if (pg_ != nullptr) {
    // running() reaps a postmaster that exited, so that no zombie keeps its
    // pid (and its lock file) alive.
    if (!postmaster_dead_ && !pg_->running()) {
      postmaster_dead_ = true;
      backoff_ = options_.first_backoff;
      next_attempt_ = now;
      log::Error("embedded_postgres_died")
          .Kv("data_dir", pg_->data_dir().string())
          .Kv("log_tail", pg_->LogTail(5));
      Report(false);  // before the restart, which can take a while
      pg_->KillOrphans();
    }
    if (postmaster_dead_ && now >= next_attempt_) {
      const absl::Status s = pg_->Restart();
      if (s.ok()) {
        postmaster_dead_ = false;
        ++restarts_;
        log::Info("embedded_postgres_restarted").Kv("pid", pg_->pid()).Kv("restarts", restarts_);
      } else {
        log::Warning("embedded_postgres_restart_failed")
            .Kv("error", s.message())
            .Kv("retry_in_ms", backoff_.count());
        next_attempt_ = std::chrono::steady_clock::now() + backoff_;
        backoff_ = std::min(backoff_ * 2, options_.max_backoff);
      }
    }
  }
  // The connection string may be a URI or key=value pairs: it is expanded as
  // dbname, with a bound on how long an unreachable host can hold the probe;
  // the probe asks the maintenance database, so that it never shows among
  // the server's own database's backends.
  const char* keys[] = {"dbname", "connect_timeout", "application_name", "dbname", nullptr};
  const char* values[] = {conninfo_.c_str(), "2", "roar-supervisor", "postgres", nullptr};
  Report(!postmaster_dead_ && PQpingParams(keys, values, 1) == PQPING_OK);
}

void DatabaseSupervisor::Report(bool up) {
  if (up == up_) return;
  up_ = up;
  if (!up) ++outages_;
  if (up) {
    log::Info("database_available");
  } else {
    log::Warning("database_unavailable").Kv("embedded", pg_ != nullptr);
  }
  if (on_change_) on_change_(up);
}

}  // namespace roar::server
