// TokenService (roar.v1): administration of bearer tokens, on the database
// thread pool; every call needs an admin token when the server checks tokens.
#pragma once

#include "auth.h"
#include "roar/v1/tokens.grpc.pb.h"

namespace boost::asio {
class thread_pool;
}

namespace roar::server {

class TokenServiceImpl final : public v1::TokenService::CallbackService {
 public:
  // `refresher` (may be null) reloads the tokens after every change, before
  // the reply.
  TokenServiceImpl(TokenAdmin* admin, TokenRefresher* refresher, boost::asio::thread_pool* pool,
                   const Authorizer* auth);

  grpc::ServerUnaryReactor* CreateToken(grpc::CallbackServerContext* context,
                                        const v1::CreateTokenRequest* request,
                                        v1::CreateTokenResponse* response) override;
  grpc::ServerUnaryReactor* RevokeToken(grpc::CallbackServerContext* context,
                                        const v1::RevokeTokenRequest* request,
                                        v1::RevokeTokenResponse* response) override;
  grpc::ServerUnaryReactor* ListTokens(grpc::CallbackServerContext* context,
                                       const v1::ListTokensRequest* request,
                                       v1::ListTokensResponse* response) override;

 private:
  TokenAdmin* admin_;
  TokenRefresher* refresher_;
  boost::asio::thread_pool* pool_;
  const Authorizer* auth_;
};

}  // namespace roar::server
