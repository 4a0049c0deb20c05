// Who may call what: bearer tokens (stored hashed in roar.tokens, db/tokens.h)
// checked against the access each RPC needs.
#pragma once

#include <grpcpp/server_context.h>
#include <grpcpp/support/server_callback.h>
#include <grpcpp/support/status.h>

#include <memory>
#include <mutex>
#include <string>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "db/tokens.h"
#include "roar/server/options.h"

namespace roar::server {

// What an RPC does, hence the token role it needs.
enum class Access { kRead, kWrite, kAdmin };

// SHA-256 of `text` (32 raw bytes).
std::string Sha256(const std::string& text);

// Checks calls against the live tokens. Thread-safe; Check never blocks on
// the database (the tokens are refreshed in the background).
class Authorizer {
 public:
  explicit Authorizer(AuthMode mode) : mode_(mode) {}
  AuthMode mode() const { return mode_; }

  // OK; UNAUTHENTICATED for a missing, malformed, unknown or revoked token;
  // PERMISSION_DENIED for a token whose role is too weak. A token that is
  // given is always checked, even where none is needed.
  grpc::Status Check(const grpc::ServerContextBase& context, Access needed) const;

  // Replaces the live tokens (keyed by their SHA-256).
  void Replace(absl::flat_hash_map<std::string, TokenInfo> tokens);

 private:
  AuthMode mode_;
  mutable std::mutex mu_;
  std::shared_ptr<const absl::flat_hash_map<std::string, TokenInfo>> tokens_ =
      std::make_shared<absl::flat_hash_map<std::string, TokenInfo>>();
};

// OK when `context`'s call may do `needed` (always, without an authorizer);
// otherwise the reason it may not.
grpc::Status Admit(const Authorizer* auth, const grpc::ServerContextBase& context,
                   Access needed);

}  // namespace roar::server
