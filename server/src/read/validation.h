// Checks of client input shared by the services; every error is
// INVALID_ARGUMENT naming the offending field.
#pragma once

#include <string>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"

namespace roar::server {

// Longest entity, predicate or feature name, in characters (code points).
inline constexpr size_t kMaxNameLength = 200;

// The rule for a name the server stores (an object, action, role, predicate
// or feature), the same as the SQL domain roar.name checks
// (sql/migrations/007_names.sql; a test holds the two to the same answers):
// valid UTF-8; 1-200 characters, counted as code points; no leading or
// trailing space; no control character (U+0000-U+001F, U+007F-U+009F); no
// invisible formatting character (Unicode category Cf, such as U+200B,
// U+202E and U+FEFF, and the separators U+2028, U+2029). The error names the
// field, the character and where it is.
absl::Status CheckName(const std::string& field, const std::string& value);
// The same, naming the field only when the value is wrong: for the items of a
// request, whose field names ("scene_objects[7]") cost more than the check.
absl::Status CheckName(absl::FunctionRef<std::string()> field, const std::string& value);
// What a name that is only looked up must be: the rule above, but for the C1
// controls and invisible formatting characters that the earlier rule (before
// sql/migrations/007_names.sql) let in, so that a name stored then stays
// readable; one that does not exist is simply not found.
absl::Status CheckLookupName(const std::string& field, const std::string& value);
absl::Status CheckLookupName(absl::FunctionRef<std::string()> field, const std::string& value);
// A finite number in [0, 1].
absl::Status CheckUnit(const std::string& field, double value);
// A batch of `size` items is at most `limit`.
absl::Status CheckBatch(const std::string& field, size_t size, size_t limit);

}  // namespace roar::server
