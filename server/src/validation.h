// Checks of client input shared by the services; every error is
// INVALID_ARGUMENT naming the offending field.
#pragma once

#include <string>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"

namespace roar::server {

// Longest entity, predicate or feature name (same as the SQL domain roar.name).
inline constexpr size_t kMaxNameLength = 200;

// A name is 1-200 characters, without surrounding blanks or control characters.
absl::Status CheckName(const std::string& field, const std::string& value);
// The same, naming the field only when the value is wrong: for the items of a
// request, whose field names ("scene_objects[7]") cost more than the check.
absl::Status CheckName(absl::FunctionRef<std::string()> field, const std::string& value);
// A finite number in [0, 1].
absl::Status CheckUnit(const std::string& field, double value);
// A batch of `size` items is at most `limit`.
absl::Status CheckBatch(const std::string& field, size_t size, size_t limit);

}  // namespace roar::server
