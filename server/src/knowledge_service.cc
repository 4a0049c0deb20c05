// KnowledgeService: thin handlers that run store calls on the thread pool.
#include "knowledge_service.h"

#include "grpc_util.h"

namespace roar::server {

KnowledgeServiceImpl::KnowledgeServiceImpl(Store* store, boost::asio::thread_pool* pool,
                                           const Authorizer* auth)
    : store_(store), pool_(pool), auth_(auth) {}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::Observe(grpc::CallbackServerContext* context,
                                                        const v1::ObserveRequest* request,
                                                        v1::ObserveResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kWrite)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return store_->Observe(*request, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::SetFeatures(grpc::CallbackServerContext* context,
                                                            const v1::SetFeaturesRequest* request,
                                                            v1::SetFeaturesResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kWrite)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return store_->SetFeatures(*request, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::GetFeatures(grpc::CallbackServerContext* context,
                                                            const v1::GetFeaturesRequest* request,
                                                            v1::GetFeaturesResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kRead)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return store_->GetFeatures(*request, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::DefinePredicate(
    grpc::CallbackServerContext* context, const v1::DefinePredicateRequest* request,
    v1::DefinePredicateResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return store_->DefinePredicate(*request, deadline);
  });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::ListPredicates(
    grpc::CallbackServerContext* context, const v1::ListPredicatesRequest* request,
    v1::ListPredicatesResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kRead)) return denied;
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return store_->ListPredicates(*request, deadline);
  });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::ListEntities(grpc::CallbackServerContext* context,
                                                             const v1::ListEntitiesRequest* request,
                                                             v1::ListEntitiesResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kRead)) return denied;
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return store_->ListEntities(*request, deadline);
  });
}

}  // namespace roar::server
