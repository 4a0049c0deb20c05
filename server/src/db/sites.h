// Site administration: subscriptions to peer sites' publications (logical
// replication), their state and errors, the watcher that stops a
// subscription stuck on a row it cannot apply; the replication role's login.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "roar/v1/sites.pb.h"

// libpq's connection (PGconn), declared here so that libpq stays inside the
// db layer.
struct pg_conn;

namespace roar::server {

// Gives the role roar_replication its login and password (peers connect as
// it). An empty password leaves the role as it is.
absl::Status EnsureReplicationRole(const std::string& conninfo, const std::string& password);

// The last error of a subscription's workers, read from the PostgreSQL log.
struct WorkerError {
  std::string pid;
  // "" when the log line carries none (log_line_prefix without %e).
  std::string sqlstate;
  std::string message;
};

// Reads the PostgreSQL server log as it grows (from its last 4 MiB at
// first): which worker serves which subscription, and each subscription's
// last error since it was created or resumed (roar.log_site_event marks).
// Thread-safe.
class SubscriptionLog {
 public:
  explicit SubscriptionLog(std::filesystem::path log);
  // The last error of each subscription (by subscription name).
  std::map<std::string, WorkerError> Errors();

 private:
  void ReadNewLines();
  std::mutex mu_;
  std::filesystem::path path_;
  std::streamoff offset_ = -1;
  std::map<std::string, std::string> worker_;  // pid -> subscription
  std::map<std::string, WorkerError> errors_;
};

// Whether `sqlstate` says a row could not be applied (a constraint, a data
// or schema mismatch, a trigger's exception), as opposed to a connection,
// resource or shutdown error that a retry gets past.
bool IsRowError(const std::string& sqlstate);

// Adds, removes, resumes and lists this site's peers, and watches their
// subscriptions. Each call uses its own connection; thread-safe.
class SiteAdmin {
 public:
  // `pg_log` is the PostgreSQL server log when the server can read it (the
  // embedded cluster's), for the subscriptions' errors.
  SiteAdmin(std::string conninfo, std::string local_site, std::filesystem::path pg_log);
  ~SiteAdmin();

  // Checks that `dsn` reaches a ROAR database of site `name` (not this one),
  // creates the replication slot there and subscribes to its publication,
  // copying its existing evidence. Adding a peer again with the same DSN
  // (a retry) returns it as it is.
  absl::StatusOr<v1::Site> Add(const v1::AddSiteRequest& request,
                               std::chrono::system_clock::time_point deadline);
  // Drops the subscription and, if the peer is reachable, its slot.
  absl::StatusOr<v1::RemoveSiteResponse> Remove(const v1::RemoveSiteRequest& request,
                                                std::chrono::system_clock::time_point deadline);
  // Enables a stopped or disabled subscription again (idempotent).
  absl::StatusOr<v1::Site> Resume(const v1::ResumeSiteRequest& request,
                                  std::chrono::system_clock::time_point deadline);
  absl::StatusOr<v1::ListSitesResponse> List(std::chrono::system_clock::time_point deadline);

  // Starts the watcher: every `period` it compares each subscription's error
  // count with the log, and stops (disables, recording why in
  // roar.site_stops) one whose worker failed `strikes` times in a row on a
  // row it cannot apply. Connection errors never stop one: PostgreSQL
  // retries those by itself. Without a log it cannot tell them apart and
  // stops none. A peer that lost this site's slot (rebuilt) is subscribed
  // to again, copying what it holds. Reports new predicate conflicts in the
  // log.
  void StartWatcher(std::chrono::milliseconds period = std::chrono::seconds(1), int strikes = 3);
  // Stops and joins the watcher (idempotent).
  void StopWatcher();

 private:
  absl::StatusOr<v1::Site> Find(const std::string& name);
  void WatchOnce();
  // Subscribes to `site` again if it answers as itself but has lost this
  // site's slot (rebuilt); true if it did.
  bool MaybeResubscribe(const std::string& site, const std::string& dsn, const std::string& slot);
  std::string conninfo_;
  std::string local_site_;
  std::unique_ptr<SubscriptionLog> log_;
  // Add, Remove, Resume and the watcher's changes to a subscription
  // (stopping one, subscribing to a rebuilt peer again) one at a time, so
  // that the watcher never re-creates or stops a subscription an operator
  // has just removed or resumed (recursive: resubscribing is Remove + Add).
  std::recursive_mutex membership_mu_;

  std::mutex watch_mu_;
  std::condition_variable watch_cv_;
  bool watch_stop_ = false;
  std::thread watcher_;
  // Watcher thread only: whether any peer subscription exists, asked over a
  // connection of its own to the `postgres` maintenance database (true when
  // it cannot tell). pg_subscription is a cluster-wide catalog, so an idle
  // server with no peers sends its own database no query.
  bool AnySubscription();
  pg_conn* probe_ = nullptr;  // libpq's PGconn
  int strikes_needed_ = 3;
  // Watcher thread only: per subscription, the error count last seen and
  // the row errors in a row since.
  std::map<std::string, uint64_t> errors_seen_;
  std::map<std::string, int> strikes_;
  int64_t conflicts_seen_ = -1;
  std::map<std::string, std::chrono::steady_clock::time_point> slot_checked_;
};

// The subscription of a peer ("roar_peer_<name>") and the slot this site
// uses on peers ("roar_sub_<local site>"), as PostgreSQL identifiers.
std::string SubscriptionName(const std::string& peer);
std::string SlotName(const std::string& local_site);

// `dsn` with its password replaced by "***".
std::string MaskPassword(const std::string& dsn);

}  // namespace roar::server
