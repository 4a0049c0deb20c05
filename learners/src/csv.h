// A small CSV reader (RFC 4180 quoting) for the learners' input files.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace roar::learners::internal {

// One record and the line it starts on (1-based).
struct CsvRow {
  size_t line = 0;
  std::vector<std::string> fields;
};

// Splits `text` into records; blank lines are skipped. INVALID_ARGUMENT
// names `name`, line and column of an unterminated quote or of the first byte
// that is not UTF-8 (names go on to JSON, models and the server, all UTF-8).
absl::StatusOr<std::vector<CsvRow>> ParseCsv(std::string_view text, const std::string& name);

}  // namespace roar::learners::internal
