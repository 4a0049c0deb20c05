// SiteService (roar.v1): administration of this site's peers, run on the
// database thread pool.
#pragma once

#include "roar/v1/sites.grpc.pb.h"
#include "auth.h"
#include "sites.h"

namespace boost::asio {
class thread_pool;
}

namespace roar::server {

class SiteServiceImpl final : public v1::SiteService::CallbackService {
 public:
  SiteServiceImpl(SiteAdmin* admin, boost::asio::thread_pool* pool, const Authorizer* auth);

  grpc::ServerUnaryReactor* AddSite(grpc::CallbackServerContext* context,
                                    const v1::AddSiteRequest* request, v1::Site* response) override;
  grpc::ServerUnaryReactor* RemoveSite(grpc::CallbackServerContext* context,
                                       const v1::RemoveSiteRequest* request,
                                       v1::RemoveSiteResponse* response) override;
  grpc::ServerUnaryReactor* ListSites(grpc::CallbackServerContext* context,
                                      const v1::ListSitesRequest* request,
                                      v1::ListSitesResponse* response) override;
  grpc::ServerUnaryReactor* ResumeSite(grpc::CallbackServerContext* context,
                                       const v1::ResumeSiteRequest* request,
                                       v1::Site* response) override;

 private:
  SiteAdmin* admin_;
  boost::asio::thread_pool* pool_;
  const Authorizer* auth_;
};

}  // namespace roar::server
