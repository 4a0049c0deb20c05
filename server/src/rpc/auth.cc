// Bearer tokens: the check on every call.
#include "rpc/auth.h"

#include <openssl/evp.h>

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"

namespace roar::server {
namespace {

v1::TokenRole Needed(Access access) {
  switch (access) {
    case Access::kRead:
      return v1::TOKEN_ROLE_READER;
    case Access::kWrite:
      return v1::TOKEN_ROLE_WRITER;
    case Access::kAdmin:
      return v1::TOKEN_ROLE_ADMIN;
  }
  return v1::TOKEN_ROLE_ADMIN;
}

}  // namespace

std::string Sha256(const std::string& text) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  EVP_Digest(text.data(), text.size(), digest, &size, EVP_sha256(), nullptr);
  return std::string(reinterpret_cast<const char*>(digest), size);
}

grpc::Status Authorizer::Check(const grpc::ServerContextBase& context, Access needed) const {
  if (mode_ == AuthMode::kOff) return grpc::Status::OK;
  const auto& metadata = context.client_metadata();
  auto it = metadata.find("authorization");
  if (it == metadata.end()) {
    if (needed == Access::kRead && mode_ == AuthMode::kWrites) return grpc::Status::OK;
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        absl::StrCat("this call needs a token with role ", TokenRoleName(Needed(needed)),
                                     " (metadata 'authorization: Bearer SECRET'; an "
                                     "administrator makes one with roar token create)"));
  }
  std::string value(it->second.data(), it->second.size());
  constexpr std::string_view kBearer = "Bearer ";
  if (!value.starts_with(kBearer) || value.size() == kBearer.size()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "malformed authorization metadata: expected 'Bearer SECRET'");
  }
  std::string hash = Sha256(value.substr(kBearer.size()));
  std::shared_ptr<const absl::flat_hash_map<std::string, TokenInfo>> tokens;
  {
    std::lock_guard<std::mutex> lock(mu_);
    tokens = tokens_;
  }
  auto token = tokens->find(hash);
  if (token == tokens->end()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "unknown or revoked token");
  }
  if (token->second.role < Needed(needed)) {
    return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                        absl::StrCat("token '", token->second.name, "' has role ",
                                     TokenRoleName(token->second.role), "; this call needs ",
                                     TokenRoleName(Needed(needed))));
  }
  return grpc::Status::OK;
}

void Authorizer::Replace(absl::flat_hash_map<std::string, TokenInfo> tokens) {
  auto next = std::make_shared<const absl::flat_hash_map<std::string, TokenInfo>>(std::move(tokens));
  std::lock_guard<std::mutex> lock(mu_);
  tokens_ = std::move(next);
}

grpc::Status Admit(const Authorizer* auth, const grpc::ServerContextBase& context,
                   Access needed) {
  return auth == nullptr ? grpc::Status::OK : auth->Check(context, needed);
}

}  // namespace roar::server
