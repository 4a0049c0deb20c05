// Conversion of grpc::Status into absl::Status for the client.
#pragma once

#include <grpcpp/support/status.h>

#include <string_view>

#include "absl/status/status.h"

namespace roar::internal {

// Same canonical code; the message names the method and, for transport
// failures, the server address.
absl::Status FromGrpc(const grpc::Status& status, std::string_view method,
                      std::string_view address);

}  // namespace roar::internal
