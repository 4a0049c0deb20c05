// Small helpers for absl::Status / absl::StatusOr that Abseil 20220623 lacks.
#pragma once

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

// Returns from the enclosing function if `expr` (an absl::Status) is not OK.
#define ROAR_RETURN_IF_ERROR(expr)                                                   \
  do {                                                                               \
    if (absl::Status roar_status_ = (expr); !roar_status_.ok()) return roar_status_; \
  } while (false)

#define ROAR_STATUS_CONCAT_INNER_(a, b) a##b
#define ROAR_STATUS_CONCAT_(a, b) ROAR_STATUS_CONCAT_INNER_(a, b)

// `ROAR_ASSIGN_OR_RETURN(T x, StatusOr<T> expr);` declares/assigns `x` from an
// OK StatusOr, or returns its status from the enclosing function.
#define ROAR_ASSIGN_OR_RETURN(lhs, expr) \
  ROAR_ASSIGN_OR_RETURN_IMPL_(ROAR_STATUS_CONCAT_(roar_statusor_, __LINE__), lhs, expr)
#define ROAR_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                \
  if (!tmp.ok()) return std::move(tmp).status();    \
  lhs = std::move(tmp).value()

namespace roar {

// Prefixes the message of a non-OK status with `context: ` (code unchanged).
absl::Status Annotate(const absl::Status& status, std::string_view context);

}  // namespace roar
