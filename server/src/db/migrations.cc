// Applies the embedded schema migrations in order.
#include "roar/server/migrations.h"

#include <algorithm>
#include <cstdlib>
#include <pqxx/pqxx>
#include <span>
#include <string_view>

#include "absl/strings/str_cat.h"
#include "db/pg_status.h"
#include "roar/common/log.h"

namespace roar::sql {
struct EmbeddedFile {
  std::string_view name;
  std::string_view text;
};
std::span<const EmbeddedFile> files();
}  // namespace roar::sql

namespace roar::server {
namespace {

// Every server serialises migrations on this advisory lock key ("roar").
constexpr long kMigrationLock = 0x726f6172;

std::vector<Migration> LoadBuiltins() {
  std::vector<Migration> out;
  for (const auto& f : roar::sql::files()) {
    // Names are NNN_name.sql; the build only embeds files matching that.
    int version = std::atoi(std::string(f.name.substr(0, 3)).c_str());
    out.push_back(Migration{version, std::string(f.name), std::string(f.text)});
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a.version < b.version; });
  return out;
}

}  // namespace

const std::vector<Migration>& BuiltinMigrations() {
  static const std::vector<Migration> migrations = LoadBuiltins();
  return migrations;
}

absl::StatusOr<MigrationReport> ApplyMigrations(const std::string& conninfo) {
  MigrationReport report;
  try {
    pqxx::connection conn(conninfo);
    {
      pqxx::work tx(conn);
      tx.exec("SET LOCAL client_min_messages = warning");
      tx.exec1("SELECT pg_advisory_xact_lock(" + std::to_string(kMigrationLock) + ")");
      tx.exec("CREATE SCHEMA IF NOT EXISTS roar");
      tx.exec(
          "CREATE TABLE IF NOT EXISTS roar.schema_migrations ("
          " version integer PRIMARY KEY,"
          " name text NOT NULL,"
          " checksum text NOT NULL,"
          " applied_at timestamptz NOT NULL DEFAULT now())");
      // A newer release migrated this database: its triggers may notify
      // changes this release cannot read (012 names cells), so serving it
      // would answer from a read model that no longer follows the database.
      const int known = BuiltinMigrations().empty() ? 0 : BuiltinMigrations().back().version;
      pqxx::result newer = tx.exec_params(
          "SELECT version, name FROM roar.schema_migrations WHERE version > $1 ORDER BY version "
          "DESC LIMIT 1",
          known);
      if (!newer.empty()) {
        return absl::FailedPreconditionError(absl::StrCat(
            "the database's schema is at migration ", newer[0][1].as<std::string>(),
            ", newer than this roar-server knows (up to ", BuiltinMigrations().back().name,
            "): run the release that migrated it (every server of one database runs the same "
            "release)"));
      }
      tx.commit();
    }
    for (const Migration& m : BuiltinMigrations()) {
      pqxx::work tx(conn);
      tx.exec("SET LOCAL client_min_messages = warning");
      tx.exec1("SELECT pg_advisory_xact_lock(" + std::to_string(kMigrationLock) + ")");
      pqxx::result done = tx.exec_params(
          "SELECT checksum = md5($2), name FROM roar.schema_migrations WHERE version = $1",
          m.version, m.sql);
      if (!done.empty()) {
        if (!done[0][0].as<bool>()) {
          return absl::FailedPreconditionError(absl::StrCat(
              "migration ", m.name, " was applied with different contents (recorded as '",
              done[0][1].as<std::string>(),
              "'); a released migration must never change: add a new one instead"));
        }
        report.version = m.version;
        continue;
      }
      tx.exec(m.sql);
      tx.exec_params(
          "INSERT INTO roar.schema_migrations (version, name, checksum) VALUES ($1, $2, md5($3))",
          m.version, m.name, m.sql);
      tx.commit();
      report.applied.push_back(m.name);
      report.version = m.version;
      log::Info("migration_applied").Kv("migration", m.name);
    }
  } catch (...) {
    return StatusFromCurrentException("applying schema migrations");
  }
  return report;
}

absl::Status ConfigureSite(const std::string& conninfo, const std::string& site) {
  // Site names become parts of PostgreSQL identifiers (at most 63 bytes).
  if (site.empty() || site.size() > 40 ||
      site.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.") !=
          std::string::npos) {
    return absl::InvalidArgumentError(
        absl::StrCat("site name '", site, "' is invalid: 1-40 letters, digits, '_', '-' or '.'"));
  }
  try {
    pqxx::connection conn(conninfo);
    pqxx::work tx(conn);
    std::string current =
        tx.exec1("SELECT value FROM roar.settings WHERE key = 'site' FOR UPDATE")[0]
            .as<std::string>();
    if (current != site) {
      bool has_local =
          tx.exec_params1("SELECT EXISTS (SELECT 1 FROM roar.observations WHERE site = $1)",
                          current)[0]
              .as<bool>();
      if (current != "local" || has_local) {
        return absl::FailedPreconditionError(
            absl::StrCat("this database belongs to site '", current,
                         "', but the server was started with --site ", site,
                         "; start it with --site ", current, " or use another database"));
      }
      tx.exec_params("UPDATE roar.settings SET value = $1 WHERE key = 'site'", site);
      tx.exec_params("UPDATE roar.predicates SET site = $1 WHERE site = 'local'", site);
      log::Info("site_configured").Kv("site", site);
    }
    // Publish this site's own rows only (a literal: row filters take no parameters).
    std::string lit = tx.quote(site);
    tx.exec("ALTER PUBLICATION roar_evidence SET TABLE roar.observations WHERE (site = " + lit +
            "), roar.predicates WHERE (site = " + lit + ")");
    tx.commit();
  } catch (...) {
    return StatusFromCurrentException("configuring the site name");
  }
  return absl::OkStatus();
}

}  // namespace roar::server
