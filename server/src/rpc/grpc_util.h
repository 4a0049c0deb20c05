// Small helpers between absl::Status and gRPC for the services.
#pragma once

#include <grpcpp/support/status.h>

#include <chrono>
#include <string>

#include "absl/status/status.h"

namespace roar::server {

// The same canonical code and message.
inline grpc::Status ToGrpc(const absl::Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

// The deadline a handler works to: the client's, capped at `cap` from now.
inline std::chrono::system_clock::time_point EffectiveDeadline(
    std::chrono::system_clock::time_point client,
    std::chrono::seconds cap = std::chrono::seconds(60)) {
  auto limit = std::chrono::system_clock::now() + cap;
  return client < limit ? client : limit;
}

}  // namespace roar::server
