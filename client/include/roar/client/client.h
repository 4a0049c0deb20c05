// roar::Client: a typed C++ client of the ROAR server with deadlines and
// retries; errors come back as absl::Status.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "absl/status/statusor.h"

namespace roar {

// How a Client talks to the server.
struct ClientOptions {
  // Server address, host:port.
  std::string address = "127.0.0.1:50051";
  // Deadline of each call.
  std::chrono::milliseconds deadline{5000};
  // Attempts for idempotent calls that fail UNAVAILABLE (1: no retry).
  int max_attempts = 4;
  // First back-off between attempts; doubled after each one.
  std::chrono::milliseconds initial_backoff{50};
};

// Serving status reported by the server's grpc.health.v1 service.
enum class ServingStatus { kUnknown, kServing, kNotServing, kServiceUnknown };

// Name of a ServingStatus as the health protocol spells it ("SERVING", ...).
const char* ServingStatusName(ServingStatus status);

// A connection to one ROAR server. Thread-safe; calls may run concurrently.
class Client {
 public:
  explicit Client(ClientOptions options);
  ~Client();
  Client(Client&&) noexcept;
  Client& operator=(Client&&) noexcept;

  // Health of the whole server (service "") or of one service.
  absl::StatusOr<ServingStatus> Health(const std::string& service = "");

  const ClientOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace roar
