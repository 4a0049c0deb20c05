// Mapping of PostgreSQL errors to canonical status codes.
#include "db/pg_status.h"

#include <pqxx/pqxx>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"

namespace roar::server {

absl::StatusCode CodeForSqlState(std::string_view s) {
  if (s == "23505") return absl::StatusCode::kAlreadyExists;
  if (s.starts_with("23") || s.starts_with("22")) return absl::StatusCode::kInvalidArgument;
  if (s == "40001" || s == "40P01") return absl::StatusCode::kAborted;
  if (s.starts_with("08") || s == "57P01" || s == "57P02" || s == "57P03") {
    return absl::StatusCode::kUnavailable;
  }
  if (s == "42501") return absl::StatusCode::kPermissionDenied;
  if (s == "P0002") return absl::StatusCode::kNotFound;
  if (s.starts_with("53")) return absl::StatusCode::kResourceExhausted;
  if (s == "57014") return absl::StatusCode::kDeadlineExceeded;
  if (s == "0A000") return absl::StatusCode::kFailedPrecondition;
  return absl::StatusCode::kInternal;
}

std::string SqlStateOf(const pqxx::sql_error& e) {
  if (!e.sqlstate().empty()) return e.sqlstate();
  // Most specific types first.
  if (dynamic_cast<const pqxx::insufficient_privilege*>(&e)) return "42501";
  if (dynamic_cast<const pqxx::unique_violation*>(&e)) return "23505";
  if (dynamic_cast<const pqxx::foreign_key_violation*>(&e)) return "23503";
  if (dynamic_cast<const pqxx::check_violation*>(&e)) return "23514";
  if (dynamic_cast<const pqxx::not_null_violation*>(&e)) return "23502";
  if (dynamic_cast<const pqxx::restrict_violation*>(&e)) return "23001";
  if (dynamic_cast<const pqxx::integrity_constraint_violation*>(&e)) return "23000";
  if (dynamic_cast<const pqxx::data_exception*>(&e)) return "22000";
  if (dynamic_cast<const pqxx::feature_not_supported*>(&e)) return "0A000";
  if (dynamic_cast<const pqxx::undefined_table*>(&e)) return "42P01";
  if (dynamic_cast<const pqxx::undefined_column*>(&e)) return "42703";
  if (dynamic_cast<const pqxx::undefined_function*>(&e)) return "42883";
  if (dynamic_cast<const pqxx::syntax_error*>(&e)) return "42601";
  if (dynamic_cast<const pqxx::disk_full*>(&e)) return "53100";
  if (dynamic_cast<const pqxx::out_of_memory*>(&e)) return "53200";
  if (dynamic_cast<const pqxx::insufficient_resources*>(&e)) return "53000";
  if (dynamic_cast<const pqxx::plpgsql_no_data_found*>(&e)) return "P0002";
  if (dynamic_cast<const pqxx::plpgsql_too_many_rows*>(&e)) return "P0003";
  if (dynamic_cast<const pqxx::plpgsql_raise*>(&e)) return "P0001";
  return "";
}

std::string PrimaryMessage(const pqxx::sql_error& e) {
  absl::string_view text = e.what();
  text = text.substr(0, text.find('\n'));
  for (absl::string_view severity : {"ERROR:", "FATAL:", "PANIC:"}) {
    if (absl::ConsumePrefix(&text, severity)) break;
  }
  return std::string(absl::StripAsciiWhitespace(text));
}

absl::Status StatusFromCurrentException(std::string_view context_view) {
  const std::string context(context_view);
  try {
    throw;
  } catch (const pqxx::broken_connection& e) {
    return absl::UnavailableError(absl::StrCat(
        context, ": database connection lost: ", absl::StripTrailingAsciiWhitespace(e.what())));
  } catch (const pqxx::in_doubt_error& e) {
    return absl::UnavailableError(absl::StrCat(context, ": commit outcome unknown: ", e.what()));
  } catch (const pqxx::serialization_failure& e) {
    return absl::AbortedError(absl::StrCat(context, ": ", e.what(), " [SQLSTATE 40001]"));
  } catch (const pqxx::deadlock_detected& e) {
    return absl::AbortedError(absl::StrCat(context, ": ", e.what(), " [SQLSTATE 40P01]"));
  } catch (const pqxx::sql_error& e) {
    std::string state = SqlStateOf(e);
    return absl::Status(CodeForSqlState(state),
                        absl::StrCat(context, ": ", absl::StripTrailingAsciiWhitespace(e.what()),
                                     " [SQLSTATE ", state, "]"));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat(context, ": ", e.what()));
  } catch (...) {
    return absl::InternalError(absl::StrCat(context, ": unknown error"));
  }
}

std::string QuoteConnValue(const std::string& v) {
  std::string out = "'";
  for (char c : v) {
    if (c == '\'' || c == '\\') out += '\\';
    out += c;
  }
  return out + "'";
}

}  // namespace roar::server
