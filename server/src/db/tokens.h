// Bearer tokens in the database (roar.tokens, stored hashed): their
// administration, and the live ones kept current.
#pragma once

#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "roar/v1/tokens.pb.h"

namespace roar::server {

// A live token as the server knows it.
struct TokenInfo {
  std::string name;
  v1::TokenRole role = v1::TOKEN_ROLE_UNSPECIFIED;
};

// "reader", "writer", "admin" (the enum's name without its prefix; "none"
// for an unspecified or unknown role).
std::string TokenRoleName(v1::TokenRole role);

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

// Keeps the live tokens current: LISTENs on roar_tokens over a connection of
// its own and hands the live tokens to `on_tokens` when told (a token made or
// revoked anywhere — any server of the site, psql), and at once after Poke; a
// lost connection is re-made with back-off, the last known tokens staying in
// force.
class TokenRefresher {
 public:
  // Receives the live tokens, keyed by hash (from the refresher's thread).
  using OnTokens = std::function<void(absl::flat_hash_map<std::string, TokenInfo>)>;
  TokenRefresher(std::string conninfo, TokenAdmin* admin, OnTokens on_tokens);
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
  OnTokens on_tokens_;
  std::mutex mu_;
  bool stop_ = false;
  bool poked_ = false;
  std::thread thread_;
};

}  // namespace roar::server
