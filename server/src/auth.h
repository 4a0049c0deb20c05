// Who may call what: bearer tokens (stored hashed in roar.tokens) checked
// against the access each RPC needs, and their administration.
#pragma once

#include <grpcpp/server_context.h>
#include <grpcpp/support/server_callback.h>
#include <grpcpp/support/status.h>

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "roar/server/server.h"
#include "roar/v1/tokens.pb.h"

namespace roar::server {

// What an RPC does, hence the token role it needs.
enum class Access { kRead, kWrite, kAdmin };

// A live token as the server knows it.
struct TokenInfo {
  std::string name;
  v1::TokenRole role = v1::TOKEN_ROLE_UNSPECIFIED;
};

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

// Tokens in the database. Each call uses its own connection; thread-safe.
class TokenAdmin {
 public:
  explicit TokenAdmin(std::string conninfo) : conninfo_(std::move(conninfo)) {}
  absl::StatusOr<v1::CreateTokenResponse> Create(const v1::CreateTokenRequest& request);
  absl::StatusOr<v1::RevokeTokenResponse> Revoke(const v1::RevokeTokenRequest& request);
  absl::StatusOr<v1::ListTokensResponse> List();
  // The live tokens, keyed by hash.
  absl::StatusOr<absl::flat_hash_map<std::string, TokenInfo>> Live();

 private:
  std::string conninfo_;
};

// Keeps an Authorizer's tokens current: LISTENs on roar_tokens over a
// connection of its own and reloads when told (a token made or revoked
// anywhere — any server of the site, psql), and at once after Poke; a lost
// connection is re-made with back-off, the last known tokens staying in force.
class TokenRefresher {
 public:
  TokenRefresher(std::string conninfo, TokenAdmin* admin, Authorizer* auth);
  ~TokenRefresher();
  // Loads once, synchronously (at start: an error stops the start).
  absl::Status LoadNow();
  // Starts listening in the background.
  void Start();
  // Reloads soon.
  void Poke();
  void Stop();

 private:
  void Run();
  std::string conninfo_;
  TokenAdmin* admin_;
  Authorizer* auth_;
  std::mutex mu_;
  bool stop_ = false;
  bool poked_ = false;
  std::thread thread_;
};

}  // namespace roar::server
