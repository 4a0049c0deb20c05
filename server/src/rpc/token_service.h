// TokenService (roar.v1): administration of bearer tokens, on the database
// thread pool; every call needs an admin token when the server checks tokens.
#pragma once

#include "rpc/auth.h"
#include "roar/v1/tokens.grpc.pb.h"

namespace boost::asio {
class thread_pool;
}

namespace roar::server {

// Every method is raw (unary_call.h), so that malformed request bytes get
// INVALID_ARGUMENT naming the message.
using TokenServiceBase = v1::TokenService::WithRawCallbackMethod_CreateToken<
    v1::TokenService::WithRawCallbackMethod_RevokeToken<
        v1::TokenService::WithRawCallbackMethod_ListTokens<v1::TokenService::CallbackService>>>;

class TokenServiceImpl final : public TokenServiceBase {
 public:
  // `refresher` (may be null) reloads the tokens after every change, before
  // the reply.
  TokenServiceImpl(TokenAdmin* admin, TokenRefresher* refresher, boost::asio::thread_pool* pool,
                   const Authorizer* auth);

  grpc::ServerUnaryReactor* CreateToken(grpc::CallbackServerContext* context,
                                        const grpc::ByteBuffer* request,
                                        grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* RevokeToken(grpc::CallbackServerContext* context,
                                        const grpc::ByteBuffer* request,
                                        grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListTokens(grpc::CallbackServerContext* context,
                                       const grpc::ByteBuffer* request,
                                       grpc::ByteBuffer* response) override;

 private:
  TokenAdmin* admin_;
  TokenRefresher* refresher_;
  boost::asio::thread_pool* pool_;
  const Authorizer* auth_;
};

}  // namespace roar::server
