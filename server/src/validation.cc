// Input checks for the services.
#include "validation.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace roar::server {

absl::Status CheckName(absl::FunctionRef<std::string()> field, const std::string& value) {
  if (value.empty()) return absl::InvalidArgumentError(absl::StrCat(field(), ": must not be empty"));
  if (value.size() > kMaxNameLength) {
    return absl::InvalidArgumentError(
        absl::StrCat(field(), ": longer than ", kMaxNameLength, " characters"));
  }
  if (value.front() == ' ' || value.back() == ' ' || value.front() == '\t' ||
      value.back() == '\t') {
    return absl::InvalidArgumentError(
        absl::StrCat(field(), ": '", value, "' has surrounding blanks"));
  }
  for (unsigned char c : value) {
    if (c < 0x20 || c == 0x7f) {
      return absl::InvalidArgumentError(absl::StrCat(field(), ": contains a control character"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckName(const std::string& field, const std::string& value) {
  return CheckName([&] { return field; }, value);
}

absl::Status CheckUnit(const std::string& field, double value) {
  if (!std::isfinite(value) || value < 0 || value > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", value, " is not a number in [0, 1]"));
  }
  return absl::OkStatus();
}

absl::Status CheckBatch(const std::string& field, size_t size, size_t limit) {
  if (size > limit) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", size, " items exceed the limit of ", limit, " per request"));
  }
  return absl::OkStatus();
}

}  // namespace roar::server
