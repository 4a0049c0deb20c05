// Per-duty logins (duties.h).
#include "db/duties.h"

#include <libpq-fe.h>

#include <memory>
#include <pqxx/pqxx>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "db/pg_status.h"
#include "roar/common/status.h"

namespace roar::server {
namespace {

absl::StatusOr<std::string> WithUser(const std::string& conninfo, const std::string& user) {
  char* error = nullptr;
  std::unique_ptr<PQconninfoOption, void (*)(PQconninfoOption*)> options(
      PQconninfoParse(conninfo.c_str(), &error), PQconninfoFree);
  if (options == nullptr) {
    std::string message = error != nullptr ? error : "out of memory";
    PQfreemem(error);
    return absl::InvalidArgumentError(absl::StrCat("the database connection string: ", message));
  }
  std::string out;
  for (const PQconninfoOption* o = options.get(); o->keyword != nullptr; ++o) {
    if (o->val == nullptr || *o->val == 0) continue;
    const std::string key = o->keyword;
    if (key == "user" || key == "password") continue;
    absl::StrAppend(&out, key, "=", QuoteConnValue(o->val), " ");
  }
  absl::StrAppend(&out, "user=", QuoteConnValue(user));
  return out;
}

}  // namespace

absl::StatusOr<DutyConnections> DutyConnectionsFor(const std::string& owner, bool per_duty) {
  DutyConnections d{owner, owner, owner, owner};
  if (!per_duty) return d;
  ROAR_ASSIGN_OR_RETURN(d.reader, WithUser(owner, "roar_reader"));
  ROAR_ASSIGN_OR_RETURN(d.writer, WithUser(owner, "roar_writer"));
  ROAR_ASSIGN_OR_RETURN(d.admin, WithUser(owner, "roar_admin"));
  return d;
}

absl::Status EnsureDutyLogins(const DutyConnections& duties) {
  const std::vector<std::pair<std::string, const std::string*>> logins = {
      {"roar_reader", &duties.reader}, {"roar_writer", &duties.writer},
      {"roar_admin", &duties.admin}};
  try {
    pqxx::connection c(duties.owner);
    pqxx::nontransaction tx(c);
    for (const auto& [role, conninfo] : logins) {
      pqxx::result r =
          tx.exec_params("SELECT rolcanlogin FROM pg_roles WHERE rolname = $1", role);
      if (r.empty()) {
        return absl::FailedPreconditionError(
            absl::StrCat("role ", role, " does not exist (the schema migrations create it)"));
      }
      if (!r[0][0].as<bool>()) tx.exec("ALTER ROLE " + tx.quote_name(role) + " LOGIN");
    }
  } catch (...) {
    absl::Status s = StatusFromCurrentException("letting the duty roles log in");
    return absl::Status(s.code(),
                        absl::StrCat(s.message(), " (the server's database user needs CREATEROLE, "
                                                  "or an administrator runs ALTER ROLE roar_reader "
                                                  "LOGIN, and the same for roar_writer and "
                                                  "roar_admin)"));
  }
  for (const auto& [role, conninfo] : logins) {
    try {
      pqxx::connection c(*conninfo);
    } catch (...) {
      absl::Status s = StatusFromCurrentException(absl::StrCat("logging in as ", role));
      return absl::Status(s.code(), absl::StrCat(s.message(),
                                                 " (per-duty logins: the cluster must let ", role,
                                                 " connect, e.g. by a password file entry)"));
    }
  }
  return absl::OkStatus();
}

}  // namespace roar::server
