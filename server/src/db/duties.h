// Per-duty logins: the server's connections log in as the role of their duty
// rather than as one user that can SET ROLE to any of them, so that SQL run on
// a connection can do no more than its duty (sql/migrations/001_core.sql
// defines the roles):
//   read model                      roar_reader  (SELECT)
//   write pool                      roar_writer  (evidence; member of roar_reader)
//   learning, tokens, predicates    roar_admin   (member of roar_writer)
//   migrations, sites, supervision  the connection string's own user (the
//                                   owner; subscriptions need a superuser)
// A login cannot SET ROLE to a role it is not a member of, so the read model's
// connection cannot become the writer or the administrator.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace roar::server {

struct DutyConnections {
  std::string owner, reader, writer, admin;
};

// The connection strings of each duty: `owner` with its user replaced by the
// duty's role (a libpq URI or key=value string; its password, if any, is
// dropped: the duty logins authenticate by the cluster's rules, e.g. trust on
// the embedded cluster's private socket, or a password file). Without
// `per_duty` every duty uses `owner` (and takes its role with SET ROLE).
absl::StatusOr<DutyConnections> DutyConnectionsFor(const std::string& owner, bool per_duty);

// Lets roar_reader, roar_writer and roar_admin log in (ALTER ROLE ... LOGIN,
// which needs CREATEROLE; roles that can log in already are left alone) and
// checks that each duty's connection string connects; the error names the
// role and what PostgreSQL said.
absl::Status EnsureDutyLogins(const DutyConnections& duties);

}  // namespace roar::server
