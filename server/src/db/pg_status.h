// Turns libpqxx exceptions into absl::Status by SQLSTATE class, never by text.
#pragma once

#include <exception>
#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace pqxx {
class sql_error;
}

namespace roar::server {

// The SQLSTATE of a libpqxx error. libpqxx 6.4 leaves sqlstate() empty for
// some error classes (e.g. insufficient_privilege); those are recovered from
// the exception's type, which libpqxx chose by SQLSTATE.
std::string SqlStateOf(const pqxx::sql_error& error);

// The error's primary message: its first line without the severity
// ("ERROR:  "), e.g. `new row for relation "tokens" violates check constraint
// "c"` (no DETAIL, which may quote whole rows).
std::string PrimaryMessage(const pqxx::sql_error& error);

// Canonical code for a SQLSTATE: 23505 -> ALREADY_EXISTS, other class 23 and
// 22 -> INVALID_ARGUMENT, 40001/40P01 -> ABORTED, 08/57P0x -> UNAVAILABLE,
// 42501 -> PERMISSION_DENIED, P0002 -> NOT_FOUND, 53 -> RESOURCE_EXHAUSTED,
// 57014 -> DEADLINE_EXCEEDED, the rest INTERNAL.
absl::StatusCode CodeForSqlState(std::string_view sqlstate);

// Status for the exception currently being handled (call inside `catch`).
// `context` says what was being done. The SQLSTATE is kept in the message.
absl::Status StatusFromCurrentException(std::string_view context);

// A value of a key=value libpq connection string, quoted as libpq reads it
// ('...' with \ before ' and \).
std::string QuoteConnValue(const std::string& v);

}  // namespace roar::server
