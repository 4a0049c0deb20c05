// TokenService: thin handlers over TokenAdmin.
#include "rpc/token_service.h"

#include "rpc/unary_call.h"

namespace roar::server {

TokenServiceImpl::TokenServiceImpl(TokenAdmin* admin, TokenRefresher* refresher,
                                   boost::asio::thread_pool* pool, const Authorizer* auth)
    : admin_(admin), refresher_(refresher), pool_(pool), auth_(auth) {}

grpc::ServerUnaryReactor* TokenServiceImpl::CreateToken(grpc::CallbackServerContext* context,
                                                        const grpc::ByteBuffer* request,
                                                        grpc::ByteBuffer* response) {
  return OnPool<v1::CreateTokenRequest, v1::CreateTokenResponse>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto) {
        auto r = admin_->Create(req);
        // In force on this server before the reply; others pick it up within a period.
        if (r.ok() && refresher_ != nullptr && !refresher_->LoadNow().ok()) refresher_->Poke();
        return r;
      });
}

grpc::ServerUnaryReactor* TokenServiceImpl::RevokeToken(grpc::CallbackServerContext* context,
                                                        const grpc::ByteBuffer* request,
                                                        grpc::ByteBuffer* response) {
  return OnPool<v1::RevokeTokenRequest, v1::RevokeTokenResponse>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto) {
        auto r = admin_->Revoke(req);
        // In force on this server before the reply; others pick it up within a period.
        if (r.ok() && refresher_ != nullptr && !refresher_->LoadNow().ok()) refresher_->Poke();
        return r;
      });
}

grpc::ServerUnaryReactor* TokenServiceImpl::ListTokens(grpc::CallbackServerContext* context,
                                                       const grpc::ByteBuffer* request,
                                                       grpc::ByteBuffer* response) {
  return OnPool<v1::ListTokensRequest, v1::ListTokensResponse>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto&, auto) { return admin_->List(); });
}

}  // namespace roar::server
