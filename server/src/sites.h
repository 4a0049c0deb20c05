// Site administration: subscriptions to peer sites' publications (logical
// replication), their state and errors; the replication role's login.
#pragma once

#include <chrono>
#include <filesystem>
#include <string>

#include "absl/status/statusor.h"
#include "roar/v1/sites.pb.h"

namespace roar::server {

// Gives the role roar_replication its login and password (peers connect as
// it). An empty password leaves the role as it is.
absl::Status EnsureReplicationRole(const std::string& conninfo, const std::string& password);

// Adds, removes and lists this site's peers. Each call uses its own
// connection; thread-safe.
class SiteAdmin {
 public:
  // `pg_log` is the PostgreSQL server log when the server can read it (the
  // embedded cluster's), for the subscriptions' last errors.
  SiteAdmin(std::string conninfo, std::string local_site, std::filesystem::path pg_log);

  // Checks that `dsn` reaches a ROAR database of site `name` (not this one),
  // creates the replication slot there and subscribes to its publication,
  // copying its existing evidence.
  absl::StatusOr<v1::Site> Add(const v1::AddSiteRequest& request,
                               std::chrono::system_clock::time_point deadline);
  // Drops the subscription and, if the peer is reachable, its slot.
  absl::StatusOr<v1::RemoveSiteResponse> Remove(const v1::RemoveSiteRequest& request,
                                                std::chrono::system_clock::time_point deadline);
  absl::StatusOr<v1::ListSitesResponse> List(std::chrono::system_clock::time_point deadline);

 private:
  absl::StatusOr<v1::Site> Find(const std::string& name);
  std::string conninfo_;
  std::string local_site_;
  std::filesystem::path pg_log_;
};

// The subscription of a peer ("roar_peer_<name>") and the slot this site
// uses on peers ("roar_sub_<local site>"), as PostgreSQL identifiers.
std::string SubscriptionName(const std::string& peer);
std::string SlotName(const std::string& local_site);

// `dsn` with its password replaced by "***".
std::string MaskPassword(const std::string& dsn);

}  // namespace roar::server
