// SiteService: thin handlers over SiteAdmin, on the database thread pool.
#include "sites_service.h"

#include "grpc_util.h"

namespace roar::server {

SiteServiceImpl::SiteServiceImpl(SiteAdmin* admin, boost::asio::thread_pool* pool,
                                 const Authorizer* auth)
    : admin_(admin), pool_(pool), auth_(auth) {}

grpc::ServerUnaryReactor* SiteServiceImpl::AddSite(grpc::CallbackServerContext* context,
                                                   const v1::AddSiteRequest* request,
                                                   v1::Site* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return admin_->Add(*request, deadline); });
}

grpc::ServerUnaryReactor* SiteServiceImpl::RemoveSite(grpc::CallbackServerContext* context,
                                                      const v1::RemoveSiteRequest* request,
                                                      v1::RemoveSiteResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return admin_->Remove(*request, deadline); });
}

grpc::ServerUnaryReactor* SiteServiceImpl::ListSites(grpc::CallbackServerContext* context,
                                                     const v1::ListSitesRequest*,
                                                     v1::ListSitesResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kRead)) return denied;
  return OnPool(pool_, context, response, [this](auto deadline) { return admin_->List(deadline); });
}

grpc::ServerUnaryReactor* SiteServiceImpl::ResumeSite(grpc::CallbackServerContext* context,
                                                      const v1::ResumeSiteRequest* request,
                                                      v1::Site* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return admin_->Resume(*request, deadline); });
}

}  // namespace roar::server
