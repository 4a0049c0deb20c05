// Site administration on PostgreSQL logical replication.
#include "sites.h"

#include <libpq-fe.h>

#include <fstream>
#include <map>
#include <pqxx/pqxx>
#include <regex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "pg_status.h"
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
// takes URIs and key=value strings alike).
class PeerConnection {
 public:
  explicit PeerConnection(const std::string& dsn) {
    const char* keys[] = {"dbname", "connect_timeout", "application_name", nullptr};
    const char* values[] = {dsn.c_str(), "5", "roar-site-admin", nullptr};
    conn_ = PQconnectdbParams(keys, values, /*expand_dbname=*/1);
  }
  ~PeerConnection() { PQfinish(conn_); }
  bool ok() const { return PQstatus(conn_) == CONNECTION_OK; }
  std::string error() const { return PQerrorMessage(conn_); }
  // Runs a one-row query; returns its first value, or an error message.
  bool Query(const std::string& sql, const std::vector<std::string>& params, std::string* value,
             std::string* error, std::string* sqlstate = nullptr) {
    std::vector<const char*> p;
    for (const auto& x : params) p.push_back(x.c_str());
    PGresult* r = PQexecParams(conn_, sql.c_str(), static_cast<int>(p.size()), nullptr, p.data(),
                               nullptr, nullptr, 0);
    bool good = PQresultStatus(r) == PGRES_TUPLES_OK;
    if (good && PQntuples(r) > 0 && PQnfields(r) > 0 && !PQgetisnull(r, 0, 0)) {
      *value = PQgetvalue(r, 0, 0);
    } else if (good) {
      value->clear();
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

// The last error of each subscription's workers, from the server log:
// workers announce themselves with their pid, their errors carry it.
std::map<std::string, std::string> LastErrors(const std::filesystem::path& log) {
  std::map<std::string, std::string> out;
  if (log.empty()) return out;
  std::ifstream in(log, std::ios::binary);
  if (!in) return out;
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  std::streamoff start = size > (4 << 20) ? size - (4 << 20) : 0;
  in.seekg(start);
  static const std::regex kStarted(
      R"re(\[(\d+)\] LOG:  logical replication (?:apply|table synchronization) worker for subscription "([^"]+)")re");
  static const std::regex kError(R"re(\[(\d+)\] ERROR:  (.*))re");
  std::map<std::string, std::string> worker;  // pid -> subscription
  std::string line;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, kStarted)) {
      worker[m[1]] = m[2];
    } else if (std::regex_search(line, m, kError)) {
      auto it = worker.find(m[1]);
      if (it != worker.end()) out[it->second] = m[2];
    }
  }
  return out;
}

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
          "create it: CREATE ROLE roar_replication LOGIN REPLICATION PASSWORD '...'");
    }
    // The password is sent once, hashed by PostgreSQL (scram-sha-256).
    tx.exec("ALTER ROLE roar_replication WITH LOGIN PASSWORD " + tx.quote(password));
    tx.commit();
  } catch (...) {
    return StatusFromCurrentException("setting the replication role's password");
  }
  return absl::OkStatus();
}

SiteAdmin::SiteAdmin(std::string conninfo, std::string local_site, std::filesystem::path pg_log)
    : conninfo_(std::move(conninfo)),
      local_site_(std::move(local_site)),
      pg_log_(std::move(pg_log)) {}

absl::StatusOr<v1::Site> SiteAdmin::Add(const v1::AddSiteRequest& req, Clock::time_point) {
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

  // The peer must be reachable, a ROAR database, and the site it claims to be.
  PeerConnection peer(req.dsn());
  if (!peer.ok()) {
    return absl::UnavailableError(absl::StrCat("cannot connect to site '", req.name(), "' at ",
                                               MaskPassword(req.dsn()), ": ", Trim(peer.error())));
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
  // The slot is created here rather than by CREATE SUBSCRIPTION, which waits
  // forever when the peer is a database of this same cluster. A slot left by
  // an earlier subscription is reused: it resumes where that one stopped.
  const std::string slot = SlotName(local_site_);
  std::string ignored;
  if (!peer.Query("SELECT pg_create_logical_replication_slot($1, 'pgoutput')", {slot}, &ignored,
                  &error, &state) &&
      state != "42710") {
    return absl::FailedPreconditionError(absl::StrCat("cannot create the replication slot '", slot,
                                                      "' on site '", req.name(),
                                                      "': ", Trim(error)));
  }
  try {
    pqxx::connection conn(conninfo_);
    pqxx::nontransaction tx(conn);
    tx.exec("CREATE SUBSCRIPTION " + tx.quote_name(SubscriptionName(req.name())) + " CONNECTION " +
            tx.quote(req.dsn()) +
            " PUBLICATION roar_evidence WITH (create_slot = false, slot_name = " + tx.quote(slot) +
            ", copy_data = true, disable_on_error = true, binary = true)");
  } catch (const pqxx::sql_error& e) {
    if (SqlStateOf(e) == "42710") {
      return absl::AlreadyExistsError(absl::StrCat("site '", req.name(), "' is already a peer"));
    }
    return StatusFromCurrentException(absl::StrCat("subscribing to site '", req.name(), "'"));
  } catch (...) {
    return StatusFromCurrentException(absl::StrCat("subscribing to site '", req.name(), "'"));
  }
  log::Info("site_added").Kv("site", req.name()).Kv("slot", slot);
  return Find(req.name());
}

absl::StatusOr<v1::RemoveSiteResponse> SiteAdmin::Remove(const v1::RemoveSiteRequest& req,
                                                         Clock::time_point) {
  ROAR_RETURN_IF_ERROR(CheckSiteName("name", req.name()));
  v1::RemoveSiteResponse resp;
  try {
    pqxx::connection conn(conninfo_);
    pqxx::nontransaction tx(conn);
    pqxx::result sub = tx.exec_params(
        "SELECT subslotname, subconninfo FROM pg_subscription WHERE subname = $1 AND "
        "subdbid = (SELECT oid FROM pg_database WHERE datname = current_database())",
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
    if (!slot.empty()) {
      PeerConnection peer(dsn);
      std::string ignored, error;
      // The worker may still hold the slot for a moment after DISABLE.
      for (int attempt = 0; attempt < 50 && peer.ok(); ++attempt) {
        if (peer.Query("SELECT pg_drop_replication_slot($1)", {slot}, &ignored, &error)) {
          resp.set_slot_dropped(true);
          break;
        }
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

absl::StatusOr<v1::ListSitesResponse> SiteAdmin::List(Clock::time_point) {
  v1::ListSitesResponse resp;
  resp.set_site(local_site_);
  std::map<std::string, std::string> errors = LastErrors(pg_log_);
  try {
    pqxx::connection conn(conninfo_);
    pqxx::work tx(conn);
    pqxx::result rows = tx.exec(
        "SELECT substr(s.subname, 11), s.subenabled, s.subconninfo, coalesce(s.subslotname, ''),"
        "  EXISTS (SELECT 1 FROM pg_stat_subscription st WHERE st.subid = s.oid AND st.pid IS NOT "
        "NULL"
        "          AND st.relid IS NULL),"
        "  (SELECT extract(epoch FROM now() - max(st.last_msg_receipt_time)) FROM "
        "pg_stat_subscription st"
        "    WHERE st.subid = s.oid),"
        "  (SELECT count(*) FROM pg_subscription_rel r WHERE r.srsubid = s.oid AND r.srsubstate <> "
        "'r'),"
        "  coalesce(ss.apply_error_count, 0), coalesce(ss.sync_error_count, 0), s.subname "
        "FROM pg_subscription s LEFT JOIN pg_stat_subscription_stats ss ON ss.subid = s.oid "
        "WHERE s.subname LIKE 'roar_peer_%' "
        "  AND s.subdbid = (SELECT oid FROM pg_database WHERE datname = current_database()) "
        "ORDER BY 1");
    tx.commit();
    for (const auto& r : rows) {
      auto* site = resp.add_sites();
      site->set_name(r[0].as<std::string>());
      site->set_enabled(r[1].as<bool>());
      std::string dsn = r[2].as<std::string>();
      site->set_dsn(MaskPassword(dsn));
      site->set_slot(r[3].as<std::string>());
      bool worker = r[4].as<bool>();
      site->set_seconds_since_last_message(r[5].is_null() ? -1 : r[5].as<double>());
      int64_t copying = r[6].as<int64_t>();
      site->set_apply_errors(r[7].as<uint64_t>());
      site->set_sync_errors(r[8].as<uint64_t>());
      site->set_state(!site->enabled() ? "disabled"
                      : copying > 0    ? "copying"
                      : worker         ? "replicating"
                                       : "starting");
      if (auto it = errors.find(r[9].as<std::string>()); it != errors.end()) {
        site->set_last_error(it->second);
      }
      // How much of the peer's WAL this site has not confirmed yet.
      site->set_lag_bytes(-1);
      if (!site->slot().empty()) {
        PeerConnection peer(dsn);
        std::string lag, error;
        if (peer.ok() &&
            peer.Query("SELECT pg_wal_lsn_diff(pg_current_wal_lsn(), confirmed_flush_lsn)::bigint "
                       "FROM pg_replication_slots WHERE slot_name = $1",
                       {site->slot()}, &lag, &error) &&
            !lag.empty()) {
          site->set_lag_bytes(std::stoll(lag));
        }
      }
    }
  } catch (...) {
    return StatusFromCurrentException("listing sites");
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

}  // namespace roar::server
