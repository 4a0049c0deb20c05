// SiteService (roar.v1): administration of this site's peers, run on the
// database thread pool.
#pragma once

#include "rpc/auth.h"
#include "roar/v1/sites.grpc.pb.h"
#include "db/sites.h"

namespace boost::asio {
class thread_pool;
}

namespace roar::server {

// Every method is raw (unary_call.h), so that malformed request bytes get
// INVALID_ARGUMENT naming the message.
using SiteServiceBase = v1::SiteService::WithRawCallbackMethod_AddSite<
    v1::SiteService::WithRawCallbackMethod_RemoveSite<
        v1::SiteService::WithRawCallbackMethod_ListSites<
            v1::SiteService::WithRawCallbackMethod_ResumeSite<v1::SiteService::CallbackService>>>>;

class SiteServiceImpl final : public SiteServiceBase {
 public:
  SiteServiceImpl(SiteAdmin* admin, boost::asio::thread_pool* pool, const Authorizer* auth);

  grpc::ServerUnaryReactor* AddSite(grpc::CallbackServerContext* context,
                                    const grpc::ByteBuffer* request,
                                    grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* RemoveSite(grpc::CallbackServerContext* context,
                                       const grpc::ByteBuffer* request,
                                       grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListSites(grpc::CallbackServerContext* context,
                                      const grpc::ByteBuffer* request,
                                      grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ResumeSite(grpc::CallbackServerContext* context,
                                       const grpc::ByteBuffer* request,
                                       grpc::ByteBuffer* response) override;

 private:
  SiteAdmin* admin_;
  boost::asio::thread_pool* pool_;
  const Authorizer* auth_;
};

}  // namespace roar::server
