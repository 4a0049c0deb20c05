// KnowledgeService: thin handlers that run store calls on the thread pool.
#include "knowledge_service.h"

#include <boost/asio/post.hpp>
#include <boost/asio/thread_pool.hpp>

#include "grpc_util.h"

namespace roar::server {
namespace {

// Runs `call(deadline)` -> StatusOr<Response> on the pool and finishes the RPC.
template <typename Response, typename Call>
grpc::ServerUnaryReactor* OnPool(boost::asio::thread_pool* pool,
                                 grpc::CallbackServerContext* context, Response* response,
                                 Call call) {
  auto* reactor = context->DefaultReactor();
  auto deadline = EffectiveDeadline(context->deadline());
  boost::asio::post(*pool, [reactor, response, deadline, call = std::move(call)]() mutable {
    auto result = call(deadline);
    if (result.ok()) *response = std::move(*result);
    reactor->Finish(ToGrpc(result.status()));
  });
  return reactor;
}

}  // namespace

KnowledgeServiceImpl::KnowledgeServiceImpl(Store* store, boost::asio::thread_pool* pool)
    : store_(store), pool_(pool) {}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::Observe(grpc::CallbackServerContext* context,
                                                        const v1::ObserveRequest* request,
                                                        v1::ObserveResponse* response) {
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return store_->Observe(*request, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::SetFeatures(grpc::CallbackServerContext* context,
                                                            const v1::SetFeaturesRequest* request,
                                                            v1::SetFeaturesResponse* response) {
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return store_->SetFeatures(*request, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::GetFeatures(grpc::CallbackServerContext* context,
                                                            const v1::GetFeaturesRequest* request,
                                                            v1::GetFeaturesResponse* response) {
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return store_->GetFeatures(*request, deadline); });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::DefinePredicate(
    grpc::CallbackServerContext* context, const v1::DefinePredicateRequest* request,
    v1::DefinePredicateResponse* response) {
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return store_->DefinePredicate(*request, deadline);
  });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::ListPredicates(
    grpc::CallbackServerContext* context, const v1::ListPredicatesRequest* request,
    v1::ListPredicatesResponse* response) {
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return store_->ListPredicates(*request, deadline);
  });
}

grpc::ServerUnaryReactor* KnowledgeServiceImpl::ListEntities(grpc::CallbackServerContext* context,
                                                             const v1::ListEntitiesRequest* request,
                                                             v1::ListEntitiesResponse* response) {
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return store_->ListEntities(*request, deadline);
  });
}

}  // namespace roar::server
