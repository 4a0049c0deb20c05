// TokenService: thin handlers over TokenAdmin.
#include "token_service.h"

#include "grpc_util.h"

namespace roar::server {

TokenServiceImpl::TokenServiceImpl(TokenAdmin* admin, TokenRefresher* refresher,
                                   boost::asio::thread_pool* pool, const Authorizer* auth)
    : admin_(admin), refresher_(refresher), pool_(pool), auth_(auth) {}

grpc::ServerUnaryReactor* TokenServiceImpl::CreateToken(grpc::CallbackServerContext* context,
                                                        const v1::CreateTokenRequest* request,
                                                        v1::CreateTokenResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response, [this, request](auto) {
    auto r = admin_->Create(*request);
    // In force on this server before the reply; others pick it up within a period.
    if (r.ok() && refresher_ != nullptr && !refresher_->LoadNow().ok()) refresher_->Poke();
    return r;
  });
}

grpc::ServerUnaryReactor* TokenServiceImpl::RevokeToken(grpc::CallbackServerContext* context,
                                                        const v1::RevokeTokenRequest* request,
                                                        v1::RevokeTokenResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response, [this, request](auto) {
    auto r = admin_->Revoke(*request);
    // In force on this server before the reply; others pick it up within a period.
    if (r.ok() && refresher_ != nullptr && !refresher_->LoadNow().ok()) refresher_->Poke();
    return r;
  });
}

grpc::ServerUnaryReactor* TokenServiceImpl::ListTokens(grpc::CallbackServerContext* context,
                                                       const v1::ListTokensRequest*,
                                                       v1::ListTokensResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response, [this](auto) { return admin_->List(); });
}

}  // namespace roar::server
