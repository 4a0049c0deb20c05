// Status helpers.
#include "roar/common/status.h"

#include "absl/strings/str_cat.h"

namespace roar {

absl::Status Annotate(const absl::Status& status, std::string_view context) {
  if (status.ok()) return status;
  return absl::Status(status.code(), absl::StrCat(std::string(context), ": ", status.message()));
}

}  // namespace roar
