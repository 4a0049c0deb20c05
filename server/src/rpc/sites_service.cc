// SiteService: thin handlers over SiteAdmin, on the database thread pool.
#include "rpc/sites_service.h"

#include "rpc/unary_call.h"

namespace roar::server {

SiteServiceImpl::SiteServiceImpl(SiteAdmin* admin, boost::asio::thread_pool* pool,
                                 const Authorizer* auth)
    : admin_(admin), pool_(pool), auth_(auth) {}

grpc::ServerUnaryReactor* SiteServiceImpl::AddSite(grpc::CallbackServerContext* context,
                                                   const grpc::ByteBuffer* request,
                                                   grpc::ByteBuffer* response) {
  return OnPool<v1::AddSiteRequest, v1::Site>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto deadline) { return admin_->Add(req, deadline); });
}

grpc::ServerUnaryReactor* SiteServiceImpl::RemoveSite(grpc::CallbackServerContext* context,
                                                      const grpc::ByteBuffer* request,
                                                      grpc::ByteBuffer* response) {
  return OnPool<v1::RemoveSiteRequest, v1::RemoveSiteResponse>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto deadline) { return admin_->Remove(req, deadline); });
}

grpc::ServerUnaryReactor* SiteServiceImpl::ListSites(grpc::CallbackServerContext* context,
                                                     const grpc::ByteBuffer* request,
                                                     grpc::ByteBuffer* response) {
  return OnPool<v1::ListSitesRequest, v1::ListSitesResponse>(
      pool_, context, Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto&, auto deadline) { return admin_->List(deadline); });
}

grpc::ServerUnaryReactor* SiteServiceImpl::ResumeSite(grpc::CallbackServerContext* context,
                                                      const grpc::ByteBuffer* request,
                                                      grpc::ByteBuffer* response) {
  return OnPool<v1::ResumeSiteRequest, v1::Site>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto deadline) { return admin_->Resume(req, deadline); });
}

}  // namespace roar::server
