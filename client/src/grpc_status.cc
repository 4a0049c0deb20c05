// grpc::Status -> absl::Status.
#include "grpc_status.h"

#include "absl/strings/str_cat.h"

namespace roar::internal {

absl::Status FromGrpc(const grpc::Status& status, std::string_view method,
                      std::string_view address) {
  if (status.ok()) return absl::OkStatus();
  auto code = static_cast<absl::StatusCode>(status.error_code());
  if (code == absl::StatusCode::kUnavailable || code == absl::StatusCode::kDeadlineExceeded) {
    return absl::Status(code, absl::StrCat(std::string(method), ": server ", std::string(address),
                                           ": ", status.error_message()));
  }
  return absl::Status(code, status.error_message());
}

}  // namespace roar::internal
