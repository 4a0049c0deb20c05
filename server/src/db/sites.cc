// Site administration on PostgreSQL logical replication.
#include "db/sites.h"

#include <libpq-fe.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <optional>
#include <pqxx/pqxx>
#include <regex>
#include <set>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "db/pg_status.h"
#include "roar/common/log.h"
#include "roar/common/status.h"

namespace roar::server {
namespace {

using Clock = std::chrono::system_clock;

// Longest site name: it becomes part of PostgreSQL identifiers (63 bytes).
constexpr size_t kMaxSiteName = 40;

absl::Status CheckSiteName(const std::string& field, const std::string& name) {
  if (name.empty() || name.size() > kMaxSiteName ||
      name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.") !=
          std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": '", name, "' is not a site name (1-",
                                                   kMaxSiteName,
                                                   " letters, digits, '_', '-' or '.')"));
  }
  return absl::OkStatus();
}

uint32_t Fnv1a32(const std::string& s) {
  uint32_t h = 2166136261u;
  for (unsigned char c : s) {
    h ^= c;
    h *= 16777619u;
  }
  return h;
}

// A connection to a peer with a short connect timeout (plain libpq, which
// takes URIs and key=value strings alike). With a deadline, its statements
// are cancelled by the peer when it passes (statement_timeout).
class PeerConnection {
 public:
  explicit PeerConnection(const std::string& dsn,
                          std::optional<Clock::time_point> deadline = std::nullopt) {
    std::string timeout = "5";
    std::string options;
    if (deadline) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(*deadline - Clock::now());
      // At least 1 s; at most 10 min (a call without a deadline).
      left = std::clamp(left, std::chrono::milliseconds(1000), std::chrono::milliseconds(600000));
      timeout = std::to_string(std::min<int64_t>(5, (left.count() + 999) / 1000));
      options = absl::StrCat("-c statement_timeout=", left.count());
    }
    const char* keys[] = {"dbname", "connect_timeout", "application_name", "options", nullptr};
    const char* values[] = {dsn.c_str(), timeout.c_str(), "roar-site-admin", options.c_str(),
                            nullptr};
    conn_ = PQconnectdbParams(keys, values, /*expand_dbname=*/1);
  }
  ~PeerConnection() { PQfinish(conn_); }
  bool ok() const { return PQstatus(conn_) == CONNECTION_OK; }
  std::string error() const { return PQerrorMessage(conn_); }
  // Runs a query; returns the first value of its first row ("" if none), or
  // an error message (and SQLSTATE).
  bool Query(const std::string& sql, const std::vector<std::string>& params, std::string* value,
             std::string* error, std::string* sqlstate = nullptr) {
    std::vector<std::vector<std::string>> rows;
    if (!QueryRows(sql, params, &rows, error, sqlstate)) return false;
    value->clear();
    if (!rows.empty() && !rows[0].empty()) *value = rows[0][0];
    return true;
  }
  // Runs a query; returns every row's values (NULL as "").
  bool QueryRows(const std::string& sql, const std::vector<std::string>& params,
                 std::vector<std::vector<std::string>>* rows, std::string* error,
                 std::string* sqlstate = nullptr) {
    std::vector<const char*> p;
    for (const auto& x : params) p.push_back(x.c_str());
    PGresult* r = PQexecParams(conn_, sql.c_str(), static_cast<int>(p.size()), nullptr, p.data(),
                               nullptr, nullptr, 0);
    bool good = PQresultStatus(r) == PGRES_TUPLES_OK;
    rows->clear();
    if (good) {
      for (int i = 0; i < PQntuples(r); ++i) {
        auto& row = rows->emplace_back();
        for (int j = 0; j < PQnfields(r); ++j) {
          row.push_back(PQgetisnull(r, i, j) ? "" : PQgetvalue(r, i, j));
        }
      }
    } else {
      *error = PQresultErrorMessage(r);
      if (sqlstate != nullptr) {
        const char* s = PQresultErrorField(r, PG_DIAG_SQLSTATE);
        *sqlstate = s ? s : "";
      }
    }
    PQclear(r);
    return good;
  }

 private:
  PGconn* conn_;
};

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ' || s.back() == '\r')) s.pop_back();
  return s;
}

// libpq reports a refused login only in its message (a failed connection has
// no SQLSTATE); the server's wording is fixed for each authentication method.
bool IsAuthenticationFailure(const std::string& libpq_message) {
  return libpq_message.find("authentication failed") != std::string::npos ||
         libpq_message.find("no pg_hba.conf entry") != std::string::npos ||
         libpq_message.find("pg_hba.conf rejects") != std::string::npos;
}

// The distinct sites of roar.observations, by a walk of its primary key
// (one index probe per site, however many rows).
constexpr const char* kSitesHeld =
    "WITH RECURSIVE s(site) AS ("
    "  SELECT min(site) FROM roar.observations"
    "  UNION ALL"
    "  SELECT (SELECT min(o.site) FROM roar.observations o WHERE o.site > s.site) FROM s"
    "   WHERE s.site IS NOT NULL) "
    "SELECT site FROM s WHERE site IS NOT NULL";

constexpr const char* kCurrentDb =
    "subdbid = (SELECT oid FROM pg_database WHERE datname = current_database())";

}  // namespace

std::string SubscriptionName(const std::string& peer) { return "roar_peer_" + peer; }

std::string SlotName(const std::string& local_site) {
  std::string clean;
  for (char c : local_site.substr(0, 32)) {
    clean +=
        (std::isalnum(static_cast<unsigned char>(c)) ? static_cast<char>(std::tolower(c)) : '_');
  }
  char hash[9];
  std::snprintf(hash, sizeof hash, "%08x", Fnv1a32(local_site));
  return "roar_sub_" + clean + "_" + hash;
}

std::string MaskPassword(const std::string& dsn) {
  char* err = nullptr;
  PQconninfoOption* opts = PQconninfoParse(dsn.c_str(), &err);
  if (opts == nullptr) {
    if (err != nullptr) PQfreemem(err);
    return "(unparsable connection string)";
  }
  std::string out;
  for (PQconninfoOption* o = opts; o->keyword != nullptr; ++o) {
    if (o->val == nullptr || *o->val == '\0') continue;
    if (!out.empty()) out += ' ';
    out += o->keyword;
    out += '=';
    out += std::string(o->keyword) == "password" ? "***" : o->val;
  }
  PQconninfoFree(opts);
  return out;
}

absl::Status EnsureReplicationRole(const std::string& conninfo, const std::string& password) {
  if (password.empty()) return absl::OkStatus();
  try {
    pqxx::connection conn(conninfo);
    pqxx::work tx(conn);
    if (tx.exec("SELECT 1 FROM pg_roles WHERE rolname = 'roar_replication'").empty()) {
      return absl::FailedPreconditionError(
          "the role roar_replication does not exist (the migrating user may not create roles); "
          "create it: CREATE ROLE roar_replication LOGIN REPLICATION PASSWORD '...'; GRANT SELECT "
          "ON roar.observations, roar.predicates, roar.settings TO roar_replication");
    }
    // The password is sent once, hashed by PostgreSQL (scram-sha-256).
    tx.exec("ALTER ROLE roar_replication WITH LOGIN PASSWORD " + tx.quote(password));
    tx.commit();
  } catch (...) {
    return StatusFromCurrentException("setting the replication role's password");
  }
  return absl::OkStatus();
}

bool IsRowError(const std::string& sqlstate) {
  if (sqlstate.size() != 5) return false;
  // Cardinality, data, integrity, triggered data change, routine, external
  // routine, syntax or access, with check option, unsupported feature,
  // PL/pgSQL: the same row fails again however often it is retried.
  static const std::set<std::string> kRowClasses = {"21", "22", "23", "27", "2F",
                                                    "39", "42", "44", "0A", "P0"};
  return kRowClasses.count(sqlstate.substr(0, 2)) > 0;
}

SubscriptionLog::SubscriptionLog(std::filesystem::path log) : path_(std::move(log)) {}

std::map<std::string, WorkerError> SubscriptionLog::Errors() {
  std::lock_guard lock(mu_);
  ReadNewLines();
  return errors_;
}

void SubscriptionLog::ReadNewLines() {
  std::ifstream in(path_, std::ios::binary);
  if (!in) return;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) return;
  bool skip_partial = false;
  if (offset_ < 0 || size < offset_) {
    // First read (or the log was truncated): its last 4 MiB.
    worker_.clear();
    errors_.clear();
    offset_ = size > (4 << 20) ? size - (4 << 20) : 0;
    skip_partial = offset_ > 0;
  }
  if (size == offset_) return;
  in.seekg(offset_);
  std::string chunk(static_cast<size_t>(size - offset_), '\0');
  in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
  chunk.resize(static_cast<size_t>(in.gcount()));
  // Only whole lines; the rest is read next time.
  const size_t last_newline = chunk.rfind('\n');
  if (last_newline == std::string::npos) return;
  offset_ += static_cast<std::streamoff>(last_newline + 1);
  chunk.resize(last_newline);

  // "... [PID] SQLSTATE SEVERITY:  message" (the SQLSTATE with %e in
  // log_line_prefix, as the embedded cluster logs).
  static const std::regex kLine(R"re(\[(\d+)\] (?:([0-9A-Z]{5}) )?(LOG|ERROR):  (.*))re");
  static const std::regex kStarted(
      R"re(^logical replication (?:apply|table synchronization) worker for subscription "([^"]+)")re");
  static const std::regex kMark(R"re(^roar: subscription "([^"]+)" (created|resumed))re");
  size_t begin = 0;
  if (skip_partial)
    begin = chunk.find('\n') == std::string::npos ? chunk.size() : chunk.find('\n') + 1;
  std::smatch m, sub;
  while (begin < chunk.size()) {
    size_t end = chunk.find('\n', begin);
    if (end == std::string::npos) end = chunk.size();
    const std::string line = chunk.substr(begin, end - begin);
    begin = end + 1;
    // Cheap filters before the regular expressions.
    const bool error = line.find("ERROR:  ") != std::string::npos;
    if (!error && line.find("LOG:  logical replication ") == std::string::npos &&
        line.find("LOG:  roar: subscription") == std::string::npos) {
      continue;
    }
    if (!std::regex_search(line, m, kLine)) continue;
    const std::string pid = m[1], message = m[4];
    if (m[3] == "ERROR") {
      auto it = worker_.find(pid);
      if (it != worker_.end()) errors_[it->second] = WorkerError{pid, m[2], message};
    } else if (std::regex_search(message, sub, kStarted)) {
      worker_[pid] = sub[1];
    } else if (std::regex_search(message, sub, kMark)) {
      errors_.erase(sub[1]);
      std::erase_if(worker_, [&](const auto& w) { return w.second == sub[1]; });
    }
  }
}

SiteAdmin::SiteAdmin(std::string conninfo, std::string local_site, std::filesystem::path pg_log)
    : conninfo_(std::move(conninfo)), local_site_(std::move(local_site)) {
  if (!pg_log.empty()) log_ = std::make_unique<SubscriptionLog>(std::move(pg_log));
}

SiteAdmin::~SiteAdmin() { StopWatcher(); }

absl::StatusOr<v1::Site> SiteAdmin::Add(const v1::AddSiteRequest& req, Clock::time_point deadline) {
  std::lock_guard membership(membership_mu_);
  ROAR_RETURN_IF_ERROR(CheckSiteName("name", req.name()));
  if (req.dsn().empty())
    return absl::InvalidArgumentError("dsn: the peer's connection string is required");
  if (req.name() == local_site_) {
    return absl::InvalidArgumentError(absl::StrCat("'", req.name(), "' is this site"));
  }
  char* parse_error = nullptr;
  PQconninfoOption* parsed = PQconninfoParse(req.dsn().c_str(), &parse_error);
  if (parsed == nullptr) {
    std::string msg = parse_error ? Trim(parse_error) : "invalid";
    if (parse_error) PQfreemem(parse_error);
    return absl::InvalidArgumentError(absl::StrCat("dsn: ", msg));
  }
  PQconninfoFree(parsed);
  const std::string subscription = SubscriptionName(req.name());
  // A retry of an add whose answer was lost finds the subscription made.
  auto existing = [&]() -> absl::StatusOr<std::optional<std::string>> {
    try {
      pqxx::connection conn(conninfo_);
      pqxx::work tx(conn);
      pqxx::result r = tx.exec_params(
          absl::StrCat("SELECT subconninfo FROM pg_subscription WHERE subname = $1 AND ",
                       kCurrentDb),
          subscription);
      if (r.empty()) return std::optional<std::string>();
      return std::optional<std::string>(r[0][0].as<std::string>());
    } catch (...) {
      return StatusFromCurrentException(absl::StrCat("looking up site '", req.name(), "'"));
    }
  };
  auto same_or_taken = [&](const std::string& dsn) -> absl::StatusOr<v1::Site> {
    if (dsn == req.dsn()) return Find(req.name());
    return absl::AlreadyExistsError(absl::StrCat("site '", req.name(), "' is already a peer, at ",
                                                 MaskPassword(dsn),
                                                 " (remove it first to change its connection)"));
  };
  ROAR_ASSIGN_OR_RETURN(std::optional<std::string> before, existing());
  if (before) return same_or_taken(*before);

  // The peer must be reachable, a ROAR database, and the site it claims to be.
  PeerConnection peer(req.dsn(), deadline);
  if (!peer.ok()) {
    const std::string error = Trim(peer.error());
    return absl::UnavailableError(absl::StrCat(
        IsAuthenticationFailure(error)
            ? "site '" + req.name() + "' refuses the login (" + "authentication failed) at "
            : "cannot connect to site '" + req.name() + "' at ",
        MaskPassword(req.dsn()), ": ", error));
  }
  std::string peer_site, error, state;
  if (!peer.Query("SELECT roar.local_site()", {}, &peer_site, &error)) {
    return absl::FailedPreconditionError(
        absl::StrCat("the database at ", MaskPassword(req.dsn()),
                     " is not a ROAR site readable by its user: ", Trim(error)));
  }
  if (peer_site == local_site_) {
    return absl::InvalidArgumentError(absl::StrCat("the database at ", MaskPassword(req.dsn()),
                                                   " is this site ('", local_site_, "')"));
  }
  if (peer_site != req.name()) {
    return absl::FailedPreconditionError(absl::StrCat("the database at ", MaskPassword(req.dsn()),
                                                      " belongs to site '", peer_site, "', not '",
                                                      req.name(), "'"));
  }
  // A peer holding this site's rows at ids this database has not reached
  // means it lost them (restored from an old backup): its new rows must not
  // reuse those ids, which peers would take for ones they already hold.
  std::string peer_max;
  if (peer.Query("SELECT max(id) FROM roar.observations WHERE site = $1", {local_site_}, &peer_max,
                 &error) &&
      !peer_max.empty()) {
    try {
      pqxx::connection conn(conninfo_);
      pqxx::work tx(conn);
      pqxx::result advanced = tx.exec_params(
          "SELECT setval('roar.observation_id_seq', $1::bigint) FROM roar.observation_id_seq "
          "WHERE last_value < $1::bigint",
          peer_max);
      tx.commit();
      if (!advanced.empty()) {
        log::Warning("site_ids_advanced")
            .Kv("site", local_site_)
            .Kv("peer", req.name())
            .Kv("peer_holds_up_to", peer_max);
      }
    } catch (...) {
      return StatusFromCurrentException("checking this site's observation ids");
    }
  }
  // The slot is created here rather than by CREATE SUBSCRIPTION, which waits
  // forever when the peer is a database of this same cluster. A slot left by
  // an earlier subscription is reused: it resumes where that one stopped.
  const std::string slot = SlotName(local_site_);
  std::string ignored;
  if (!peer.Query("SELECT pg_create_logical_replication_slot($1, 'pgoutput')", {slot}, &ignored,
                  &error, &state) &&
      state != "42710") {
    if (state == "57014") {
      return absl::DeadlineExceededError(absl::StrCat(
          "the replication slot '", slot, "' on site '", req.name(),
          "' was not made before the deadline (it waits for the peer's open transactions); "
          "nothing was subscribed, try again"));
    }
    return absl::FailedPreconditionError(absl::StrCat("cannot create the replication slot '", slot,
                                                      "' on site '", req.name(),
                                                      "': ", Trim(error)));
  }
  try {
    pqxx::connection conn(conninfo_);
    pqxx::nontransaction tx(conn);
    // No disable_on_error: in PostgreSQL 15 a dropped connection counts as
    // an error too. The watcher stops a subscription on a row instead.
    tx.exec("CREATE SUBSCRIPTION " + tx.quote_name(subscription) + " CONNECTION " +
            tx.quote(req.dsn()) +
            " PUBLICATION roar_evidence WITH (create_slot = false, slot_name = " + tx.quote(slot) +
            ", copy_data = true, disable_on_error = false, binary = true)");
    tx.exec_params("SELECT roar.log_site_event($1, 'created')", subscription);
    tx.exec_params("DELETE FROM roar.site_stops WHERE subscription = $1", subscription);
  } catch (const pqxx::sql_error& e) {
    if (SqlStateOf(e) == "42710") {
      // Added concurrently (a retry racing its first attempt).
      ROAR_ASSIGN_OR_RETURN(std::optional<std::string> now, existing());
      if (now) return same_or_taken(*now);
    }
    return StatusFromCurrentException(absl::StrCat("subscribing to site '", req.name(), "'"));
  } catch (...) {
    return StatusFromCurrentException(absl::StrCat("subscribing to site '", req.name(), "'"));
  }
  log::Info("site_added").Kv("site", req.name()).Kv("slot", slot);
  return Find(req.name());
}

absl::StatusOr<v1::RemoveSiteResponse> SiteAdmin::Remove(const v1::RemoveSiteRequest& req,
                                                         Clock::time_point deadline) {
  ROAR_RETURN_IF_ERROR(CheckSiteName("name", req.name()));
  std::lock_guard membership(membership_mu_);
  v1::RemoveSiteResponse resp;
  try {
    pqxx::connection conn(conninfo_);
    pqxx::nontransaction tx(conn);
    pqxx::result sub = tx.exec_params(
        absl::StrCat("SELECT subslotname, subconninfo FROM pg_subscription WHERE subname = $1 AND ",
                     kCurrentDb),
        SubscriptionName(req.name()));
    if (sub.empty()) {
      return absl::NotFoundError(
          absl::StrCat("site '", req.name(), "' is not a peer of this site"));
    }
    std::string slot = sub[0][0].is_null() ? "" : sub[0][0].as<std::string>();
    std::string dsn = sub[0][1].as<std::string>();
    resp.set_slot(slot);
    std::string name = tx.quote_name(SubscriptionName(req.name()));
    tx.exec("ALTER SUBSCRIPTION " + name + " DISABLE");
    // Detach the slot and drop it ourselves: DROP SUBSCRIPTION would wait
    // for an unreachable peer, or forever on this same cluster.
    tx.exec("ALTER SUBSCRIPTION " + name + " SET (slot_name = NONE)");
    tx.exec("DROP SUBSCRIPTION " + name);
    tx.exec_params("DELETE FROM roar.site_stops WHERE subscription = $1",
                   SubscriptionName(req.name()));
    if (!slot.empty()) {
      PeerConnection peer(dsn, deadline);
      std::string ignored, error;
      // The worker may still hold the slot for a moment after DISABLE; try
      // until shortly before the deadline.
      const auto give_up = deadline - std::chrono::milliseconds(500);
      std::string state;
      while (peer.ok()) {
        if (peer.Query("SELECT pg_drop_replication_slot($1)", {slot}, &ignored, &error, &state)) {
          resp.set_slot_dropped(true);
          break;
        }
        // No such slot (the peer was rebuilt, or it was dropped by hand).
        if (state == "42704" || Clock::now() >= give_up) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      if (!resp.slot_dropped()) {
        log::Warning("site_slot_left")
            .Kv("site", req.name())
            .Kv("slot", slot)
            .Kv("error", peer.ok() ? Trim(error) : Trim(peer.error()));
      }
    }
  } catch (...) {
    return StatusFromCurrentException(absl::StrCat("removing site '", req.name(), "'"));
  }
  log::Info("site_removed").Kv("site", req.name()).Kv("slot_dropped", resp.slot_dropped());
  return resp;
}

absl::StatusOr<v1::Site> SiteAdmin::Resume(const v1::ResumeSiteRequest& req, Clock::time_point) {
  ROAR_RETURN_IF_ERROR(CheckSiteName("name", req.name()));
  std::lock_guard membership(membership_mu_);
  const std::string subscription = SubscriptionName(req.name());
  try {
    pqxx::connection conn(conninfo_);
    pqxx::work tx(conn);
    pqxx::result sub = tx.exec_params(
        absl::StrCat("SELECT subenabled FROM pg_subscription WHERE subname = $1 AND ", kCurrentDb),
        subscription);
    if (sub.empty()) {
      return absl::NotFoundError(
          absl::StrCat("site '", req.name(), "' is not a peer of this site"));
    }
    if (!sub[0][0].as<bool>()) {
      tx.exec_params("DELETE FROM roar.site_stops WHERE subscription = $1", subscription);
      tx.exec("ALTER SUBSCRIPTION " + tx.quote_name(subscription) + " ENABLE");
      tx.exec_params("SELECT roar.log_site_event($1, 'resumed')", subscription);
      tx.commit();
      log::Info("site_resumed").Kv("site", req.name());
    }
  } catch (...) {
    return StatusFromCurrentException(absl::StrCat("resuming site '", req.name(), "'"));
  }
  return Find(req.name());
}

absl::StatusOr<v1::ListSitesResponse> SiteAdmin::List(Clock::time_point deadline) {
  v1::ListSitesResponse resp;
  resp.set_site(local_site_);
  std::map<std::string, WorkerError> errors;
  if (log_) errors = log_->Errors();
  std::set<std::string> subscribed;
  std::map<std::string, std::unique_ptr<PeerConnection>> peers;
  // Sites whose evidence is held here or at a peer, and where.
  std::map<std::string, std::string> held;
  try {
    pqxx::connection conn(conninfo_);
    pqxx::work tx(conn);
    pqxx::result rows = tx.exec(absl::StrCat(
        "SELECT substr(s.subname, 11), s.subenabled, s.subconninfo, coalesce(s.subslotname, ''),"
        "  (SELECT st.pid FROM pg_stat_subscription st WHERE st.subid = s.oid"
        "     AND st.relid IS NULL AND st.pid IS NOT NULL LIMIT 1),"
        "  EXISTS (SELECT 1 FROM pg_stat_subscription st WHERE st.subid = s.oid"
        "     AND st.relid IS NULL AND st.pid IS NOT NULL"
        "     AND st.last_msg_receipt_time IS NOT NULL),"
        "  (SELECT extract(epoch FROM now() - max(st.last_msg_receipt_time))"
        "     FROM pg_stat_subscription st WHERE st.subid = s.oid),"
        "  (SELECT count(*) FROM pg_subscription_rel r"
        "     WHERE r.srsubid = s.oid AND r.srsubstate <> 'r'),"
        "  coalesce(ss.apply_error_count, 0), coalesce(ss.sync_error_count, 0), s.subname,"
        "  stop.sqlstate, stop.error "
        "FROM pg_subscription s LEFT JOIN pg_stat_subscription_stats ss ON ss.subid = s.oid "
        "LEFT JOIN roar.site_stops stop ON stop.subscription = s.subname "
        "WHERE s.subname LIKE 'roar_peer_%' AND s.",
        kCurrentDb, " ORDER BY 1"));
    for (const auto& r : tx.exec(kSitesHeld)) held.emplace(r[0].as<std::string>(), "here");
    pqxx::result conflicts = tx.exec(
        "SELECT offered_site, offered_name, offered_action, offered_role,"
        "  to_char(seen_at AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS\"Z\"'),"
        "  held_site, held_name, held_action, held_role "
        "FROM roar.sites_conflicts ORDER BY seen_at, offered_site, offered_name");
    tx.commit();
    for (const auto& r : rows) {
      auto* site = resp.add_sites();
      site->set_name(r[0].as<std::string>());
      subscribed.insert(site->name());
      site->set_enabled(r[1].as<bool>());
      std::string dsn = r[2].as<std::string>();
      site->set_dsn(MaskPassword(dsn));
      site->set_slot(r[3].as<std::string>());
      const std::string worker = r[4].is_null() ? "" : r[4].as<std::string>();
      // The apply worker runs and the peer has streamed to it (its first
      // message comes as soon as streaming starts; a worker whose peer
      // refuses to stream never gets one).
      const bool streaming = r[5].as<bool>();
      site->set_seconds_since_last_message(r[6].is_null() ? -1 : r[6].as<double>());
      int64_t copying = r[7].as<int64_t>();
      site->set_apply_errors(r[8].as<uint64_t>());
      site->set_sync_errors(r[9].as<uint64_t>());
      const std::string subscription = r[10].as<std::string>();
      const std::string quoted = conn.quote_name(subscription);
      // The error of the worker now running is current; that of one before
      // it was retried past.
      std::optional<WorkerError> error;
      if (auto it = errors.find(subscription);
          it != errors.end() && (worker.empty() || it->second.pid == worker)) {
        error = it->second;
      }
      // The peer: its lag, whether it answers, and which sites it holds.
      site->set_lag_bytes(-1);
      std::string peer_error;
      {
        PeerConnection& peer =
            *peers.emplace(site->name(), std::make_unique<PeerConnection>(dsn, deadline))
                 .first->second;
        std::string lag, qerror;
        if (!peer.ok()) {
          peer_error = Trim(peer.error());
        } else {
          if (!site->slot().empty() &&
              peer.Query(
                  "SELECT pg_wal_lsn_diff(pg_current_wal_lsn(), confirmed_flush_lsn)::bigint "
                  "FROM pg_replication_slots WHERE slot_name = $1",
                  {site->slot()}, &lag, &qerror) &&
              !lag.empty()) {
            site->set_lag_bytes(std::stoll(lag));
          }
          std::vector<std::vector<std::string>> sites;
          if (peer.QueryRows(kSitesHeld, {}, &sites, &qerror)) {
            for (const auto& s : sites) held.emplace(s[0], "at site " + site->name());
          }
        }
      }
      if (!site->enabled()) {
        site->set_resume_command("roar sites resume " + site->name());
        site->set_resume_sql("ALTER SUBSCRIPTION " + quoted + " ENABLE;");
        if (!r[11].is_null()) {
          site->set_state("stopped");
          site->set_stop_error(
              absl::StrCat(r[11].as<std::string>(), ": ", r[12].as<std::string>()));
          site->set_last_error(site->stop_error());
        } else {
          site->set_state("disabled");
        }
      } else if (worker.empty() && !peer_error.empty()) {
        const bool auth = IsAuthenticationFailure(peer_error);
        site->set_state(auth ? "authentication-failed" : "unreachable");
        site->set_last_error(absl::StrCat(auth ? "the peer refuses the login: " : "", peer_error));
      } else if (copying > 0) {
        site->set_state("copying");
      } else if (streaming) {
        site->set_state("replicating");
      } else {
        site->set_state(error ? "retrying" : "starting");
      }
      if (site->last_error().empty() && error) {
        site->set_last_error(error->sqlstate.empty()
                                 ? error->message
                                 : absl::StrCat(error->sqlstate, ": ", error->message));
      }
    }
    // A conflict holds while the offering peer still holds its definition
    // (it may have taken this site's since); one it no longer holds is
    // forgotten.
    for (const auto& c : conflicts) {
      const std::string offered_site = c[0].as<std::string>();
      if (auto p = peers.find(offered_site); p != peers.end() && p->second->ok()) {
        std::string held_there, qerror;
        if (p->second->Query(
                "SELECT count(*) FROM roar.predicates WHERE name = $1 AND "
                "action = $2 AND role = $3",
                {c[1].as<std::string>(), c[2].as<std::string>(), c[3].as<std::string>()},
                &held_there, &qerror) &&
            held_there == "0") {
          pqxx::work forget(conn);
          forget.exec_params(
              "DELETE FROM roar.predicate_conflicts WHERE offered_site = $1 AND name = $2 AND "
              "action = $3 AND role = $4",
              offered_site, c[1].as<std::string>(), c[2].as<std::string>(), c[3].as<std::string>());
          forget.commit();
          continue;
        }
      }
      auto* conflict = resp.add_conflicts();
      conflict->set_offered(absl::StrCat(c[1].as<std::string>(), " (", c[2].as<std::string>(), ", ",
                                         c[3].as<std::string>(), ") of site ", offered_site));
      conflict->set_held(absl::StrCat(c[6].as<std::string>(), " (", c[7].as<std::string>(), ", ",
                                      c[8].as<std::string>(), ") of site ",
                                      c[5].as<std::string>()));
      conflict->set_seen_at(c[4].as<std::string>());
      resp.add_warnings(absl::StrCat("predicate conflict: site ", offered_site, " defines ",
                                     conflict->offered(), "; this site holds and serves ",
                                     conflict->held()));
    }
  } catch (...) {
    return StatusFromCurrentException("listing sites");
  }
  for (const auto& [site, where] : held) {
    if (site == local_site_ || subscribed.count(site)) continue;
    resp.add_warnings(absl::StrCat(
        "site ", site, ": its evidence is held ", where,
        " but this site does not subscribe to it; replication is not transitive, every site "
        "subscribes to every other (roar sites add ",
        site, " --dsn ...)"));
  }
  return resp;
}

absl::StatusOr<v1::Site> SiteAdmin::Find(const std::string& name) {
  auto all = List(Clock::now() + std::chrono::seconds(10));
  if (!all.ok()) return all.status();
  for (const auto& s : all->sites()) {
    if (s.name() == name) return s;
  }
  return absl::NotFoundError(absl::StrCat("site '", name, "' is not a peer of this site"));
}

void SiteAdmin::StartWatcher(std::chrono::milliseconds period, int strikes) {
  std::lock_guard lock(watch_mu_);
  if (watcher_.joinable()) return;
  strikes_needed_ = std::max(1, strikes);
  watch_stop_ = false;
  watcher_ = std::thread([this, period] {
    std::unique_lock lock(watch_mu_);
    while (!watch_stop_) {
      lock.unlock();
      if (AnySubscription()) WatchOnce();
      lock.lock();
      watch_cv_.wait_for(lock, period, [this] { return watch_stop_; });
    }
  });
}

void SiteAdmin::StopWatcher() {
  {
    std::lock_guard lock(watch_mu_);
    watch_stop_ = true;
  }
  watch_cv_.notify_all();
  if (watcher_.joinable()) watcher_.join();
  if (probe_ != nullptr) {
    PQfinish(probe_);
    probe_ = nullptr;
  }
}

bool SiteAdmin::AnySubscription() {
  if (probe_ != nullptr && PQstatus(probe_) != CONNECTION_OK) {
    PQfinish(probe_);  // the database restarted: connect again
    probe_ = nullptr;
  }
  if (probe_ == nullptr) {
    // conninfo_ may be a URI or key=value pairs: expanded as dbname, then
    // the database is overridden.
    const char* keys[] = {"dbname", "dbname", "application_name", "connect_timeout", nullptr};
    const char* values[] = {conninfo_.c_str(), "postgres", "roar-site-watcher", "5", nullptr};
    probe_ = PQconnectdbParams(keys, values, 1);
    if (PQstatus(probe_) != CONNECTION_OK) {
      PQfinish(probe_);
      probe_ = nullptr;
      return true;  // cannot tell: the full pass reports what is wrong
    }
  }
  PGresult* res =
      PQexec(probe_, "SELECT EXISTS (SELECT 1 FROM pg_subscription WHERE subname LIKE 'roar_peer_%')");
  const bool known = PQresultStatus(res) == PGRES_TUPLES_OK && PQntuples(res) == 1;
  const bool any = !known || std::string_view(PQgetvalue(res, 0, 0)) == "t";
  PQclear(res);
  return any;
}

bool SiteAdmin::MaybeResubscribe(const std::string& site, const std::string& dsn,
                                 const std::string& slot) {
  // At most every 10 s per peer: it costs a connection to it.
  auto& last = slot_checked_[site];
  const auto now = std::chrono::steady_clock::now();
  if (slot.empty() || now - last < std::chrono::seconds(10)) return false;
  last = now;
  PeerConnection peer(dsn, Clock::now() + std::chrono::seconds(10));
  std::string peer_site, slots, error;
  if (!peer.ok() || !peer.Query("SELECT roar.local_site()", {}, &peer_site, &error) ||
      peer_site != site ||
      !peer.Query("SELECT count(*) FROM pg_replication_slots WHERE slot_name = $1", {slot}, &slots,
                  &error) ||
      slots != "0") {
    return false;
  }
  // Still the subscription the watcher saw (not removed or re-added by an
  // operator meanwhile)? Then nothing changes it until this is done.
  std::lock_guard membership(membership_mu_);
  try {
    pqxx::connection conn(conninfo_);
    pqxx::nontransaction tx(conn);
    // (The connection string too: removed and added again with another one,
    // it is the operator's new subscription.)
    if (tx.exec_params(absl::StrCat("SELECT 1 FROM pg_subscription WHERE subname = $1 AND "
                                    "subslotname = $2 AND subconninfo = $3 AND ",
                                    kCurrentDb),
                       SubscriptionName(site), slot, dsn)
            .empty()) {
      return false;
    }
  } catch (const std::exception&) {
    return false;
  }
  // The peer answers as the same site but has no slot for this site: it was
  // rebuilt (or the slot was dropped). The old subscription's position means
  // nothing there; a new one copies everything the peer holds now (rows
  // already held here are skipped).
  log::Warning("site_resubscribing")
      .Kv("site", site)
      .Kv("slot", slot)
      .Kv("reason", "the peer has no replication slot for this site (rebuilt, or dropped)");
  v1::RemoveSiteRequest remove;
  remove.set_name(site);
  if (auto removed = Remove(remove, Clock::now() + std::chrono::seconds(30)); !removed.ok()) {
    log::Error("site_resubscribe_failed").Kv("site", site).Kv("error", removed.status().message());
    return false;
  }
  v1::AddSiteRequest add;
  add.set_name(site);
  add.set_dsn(dsn);
  if (auto added = Add(add, Clock::now() + std::chrono::seconds(60)); !added.ok()) {
    log::Error("site_resubscribe_failed")
        .Kv("site", site)
        .Kv("error", added.status().message())
        .Kv("fix", "roar sites add " + site + " --dsn ...");
    return false;
  }
  return true;
}

void SiteAdmin::WatchOnce() {
  std::map<std::string, WorkerError> errors;
  if (log_) errors = log_->Errors();
  try {
    pqxx::connection conn(conninfo_);
    pqxx::result subs;
    {
      pqxx::work tx(conn);
      subs = tx.exec(absl::StrCat(
          "SELECT s.subname, s.subenabled,"
          "  coalesce(ss.apply_error_count, 0) + coalesce(ss.sync_error_count, 0),"
          "  EXISTS (SELECT 1 FROM roar.site_stops stop WHERE stop.subscription = s.subname),"
          "  s.subconninfo, coalesce(s.subslotname, ''),"
          "  EXISTS (SELECT 1 FROM pg_stat_subscription st WHERE st.subid = s.oid"
          "          AND st.relid IS NULL AND st.pid IS NOT NULL"
          "          AND st.last_msg_receipt_time IS NOT NULL), s.oid "
          "FROM pg_subscription s LEFT JOIN pg_stat_subscription_stats ss ON ss.subid = s.oid "
          "WHERE s.subname LIKE 'roar_peer_%' AND s.",
          kCurrentDb));
      tx.commit();
    }
    for (const auto& r : subs) {
      const std::string name = r[0].as<std::string>();
      const bool enabled = r[1].as<bool>();
      const uint64_t count = r[2].as<uint64_t>();
      const int64_t oid = r[7].as<int64_t>();
      const bool stop_recorded = r[3].as<bool>();
      if (!enabled) {
        strikes_[name] = 0;
        errors_seen_[name] = count;
        continue;
      }
      if (stop_recorded) {
        // Enabled again by hand (ALTER SUBSCRIPTION ... ENABLE).
        pqxx::work tx(conn);
        tx.exec_params("DELETE FROM roar.site_stops WHERE subscription = $1", name);
        tx.commit();
      }
      // A peer that refuses to stream (its slot is gone) fails the worker
      // before PostgreSQL counts an apply error: look whenever it does not
      // stream.
      if (!r[6].as<bool>() && MaybeResubscribe(name.substr(std::string("roar_peer_").size()),
                                               r[4].as<std::string>(), r[5].as<std::string>())) {
        errors_seen_.erase(name);
        strikes_.erase(name);
        continue;
      }
      auto seen = errors_seen_.find(name);
      if (seen == errors_seen_.end() || count < seen->second) {
        // New to this watcher, or its statistics were reset (a crash).
        errors_seen_[name] = count;
        continue;
      }
      if (count == seen->second) continue;
      auto error = errors.find(name);
      if (error != errors.end() && IsRowError(error->second.sqlstate)) {
        strikes_[name] += static_cast<int>(count - seen->second);
      } else {
        strikes_[name] = 0;
      }
      seen->second = count;
      if (strikes_[name] < strikes_needed_) continue;
      const WorkerError& e = error->second;
      {
        // Not if an operator removed or stopped it since the pass began.
        std::lock_guard membership(membership_mu_);
        pqxx::work tx(conn);
        // (By oid: a subscription removed and added again since is new.)
        if (tx.exec_params("SELECT 1 FROM pg_subscription WHERE oid = $1 AND subenabled", oid)
                .empty()) {
          continue;
        }
        tx.exec("ALTER SUBSCRIPTION " + tx.quote_name(name) + " DISABLE");
        tx.exec_params(
            "INSERT INTO roar.site_stops (subscription, sqlstate, error) VALUES ($1, $2, $3) "
            "ON CONFLICT (subscription) DO UPDATE SET sqlstate = EXCLUDED.sqlstate, "
            "error = EXCLUDED.error, stopped_at = now()",
            name, e.sqlstate, e.message);
        tx.commit();
      }
      strikes_[name] = 0;
      const std::string site = name.substr(std::string("roar_peer_").size());
      log::Error("site_stopped")
          .Kv("site", site)
          .Kv("sqlstate", e.sqlstate)
          .Kv("error", e.message)
          .Kv("failures", strikes_needed_)
          .Kv("resume", "roar sites resume " + site)
          .Kv("resume_sql", "ALTER SUBSCRIPTION \"" + name + "\" ENABLE");
    }
    // Conflicts not reported yet (all of them once after a start).
    pqxx::work tx(conn);
    pqxx::result conflicts = tx.exec(
        "SELECT offered_site, offered_name, offered_action, offered_role, held_site, held_name,"
        "  held_action, held_role, (extract(epoch FROM seen_at) * 1e6)::bigint "
        "FROM roar.sites_conflicts ORDER BY seen_at");
    tx.commit();
    int64_t newest = conflicts_seen_;
    for (const auto& c : conflicts) {
      const int64_t seen_at = c[8].as<int64_t>();
      if (seen_at <= conflicts_seen_) continue;
      newest = std::max(newest, seen_at);
      log::Warning("predicate_conflict")
          .Kv("offered_site", c[0].as<std::string>())
          .Kv("offered", absl::StrCat(c[1].as<std::string>(), " (", c[2].as<std::string>(), ", ",
                                      c[3].as<std::string>(), ")"))
          .Kv("held_site", c[4].as<std::string>())
          .Kv("held", absl::StrCat(c[5].as<std::string>(), " (", c[6].as<std::string>(), ", ",
                                   c[7].as<std::string>(), ")"))
          .Kv("rule", "the first definition a site holds wins there");
    }
    conflicts_seen_ = std::max<int64_t>(newest, 0);
  } catch (const std::exception& e) {
    // The database is down or restarting: the supervisor reports that.
    log::Debug("site_watch_failed").Kv("error", e.what());
  }
}

}  // namespace roar::server
