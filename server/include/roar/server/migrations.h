// Schema migrations: the embedded sql/migrations/NNN_name.sql files, applied in
// order and recorded in roar.schema_migrations.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace roar::server {

// One migration built into the server.
struct Migration {
  int version;       // NNN
  std::string name;  // file name, e.g. "001_core.sql"
  std::string sql;   // its text
};

// The migrations built into this binary, in version order.
const std::vector<Migration>& BuiltinMigrations();

// What ApplyMigrations did.
struct MigrationReport {
  // Names of the migrations applied by this call (empty: already current).
  std::vector<std::string> applied;
  // The schema version after the call.
  int version = 0;
};

// Applies every migration not yet recorded in the database at `conninfo`, each
// in its own transaction, under an advisory lock (concurrent servers wait).
// Re-running is a no-op. A recorded migration whose text differs from the
// built-in one is FAILED_PRECONDITION.
absl::StatusOr<MigrationReport> ApplyMigrations(const std::string& conninfo);

// Records `site` as this database's site name. A database still named "local"
// with no local observations takes the new name; one with another name is
// FAILED_PRECONDITION naming both.
absl::Status ConfigureSite(const std::string& conninfo, const std::string& site);

}  // namespace roar::server
