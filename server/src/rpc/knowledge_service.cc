// KnowledgeService: thin handlers that run store calls on the thread pool.
#include "rpc/knowledge_service.h"

#include "rpc/unary_call.h"

namespace roar::server {

KnowledgeServiceImpl::KnowledgeServiceImpl(Store* store, boost::asio::thread_pool* pool,
                                           const Authorizer* auth)
    : store_(store), pool_(pool), auth_(auth) {}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::Observe(grpc::CallbackServerContext* context,
                                                        const grpc::ByteBuffer* request,
                                                        grpc::ByteBuffer* response) {
  return OnPool<v1::ObserveRequest, v1::ObserveResponse>(
      pool_, context, Admit(auth_, *context, Access::kWrite), request, response,
      [this](const auto& req, auto deadline) { return store_->Observe(req, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::SetFeatures(grpc::CallbackServerContext* context,
                                                            const grpc::ByteBuffer* request,
                                                            grpc::ByteBuffer* response) {
  return OnPool<v1::SetFeaturesRequest, v1::SetFeaturesResponse>(
      pool_, context, Admit(auth_, *context, Access::kWrite), request, response,
      [this](const auto& req, auto deadline) { return store_->SetFeatures(req, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::GetFeatures(grpc::CallbackServerContext* context,
                                                            const grpc::ByteBuffer* request,
                                                            grpc::ByteBuffer* response) {
  return OnPool<v1::GetFeaturesRequest, v1::GetFeaturesResponse>(
      pool_, context, Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto deadline) { return store_->GetFeatures(req, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::DefinePredicate(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
    grpc::ByteBuffer* response) {
  return OnPool<v1::DefinePredicateRequest, v1::DefinePredicateResponse>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto deadline) { return store_->DefinePredicate(req, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::ListPredicates(grpc::CallbackServerContext* context,
                                                               const grpc::ByteBuffer* request,
                                                               grpc::ByteBuffer* response) {
  return OnPool<v1::ListPredicatesRequest, v1::ListPredicatesResponse>(
      pool_, context, Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto deadline) { return store_->ListPredicates(req, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::ListEntities(grpc::CallbackServerContext* context,
                                                             const grpc::ByteBuffer* request,
                                                             grpc::ByteBuffer* response) {
  return OnPool<v1::ListEntitiesRequest, v1::ListEntitiesResponse>(
      pool_, context, Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto deadline) { return store_->ListEntities(req, deadline); });
}

}  // namespace roar::server
