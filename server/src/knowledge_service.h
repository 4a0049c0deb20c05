// KnowledgeService (roar.v1): writes and administration, run on the store's
// thread pool so that gRPC threads never wait on the database.
#pragma once

#include "roar/v1/knowledge.grpc.pb.h"
#include "auth.h"
#include "store.h"

namespace boost::asio {
class thread_pool;
}

namespace roar::server {

class KnowledgeServiceImpl final : public v1::KnowledgeService::CallbackService {
 public:
  KnowledgeServiceImpl(Store* store, boost::asio::thread_pool* pool, const Authorizer* auth);

  grpc::ServerUnaryReactor* Observe(grpc::CallbackServerContext* context,
                                    const v1::ObserveRequest* request,
                                    v1::ObserveResponse* response) override;
  grpc::ServerUnaryReactor* SetFeatures(grpc::CallbackServerContext* context,
                                        const v1::SetFeaturesRequest* request,
                                        v1::SetFeaturesResponse* response) override;
  grpc::ServerUnaryReactor* GetFeatures(grpc::CallbackServerContext* context,
                                        const v1::GetFeaturesRequest* request,
                                        v1::GetFeaturesResponse* response) override;
  grpc::ServerUnaryReactor* DefinePredicate(grpc::CallbackServerContext* context,
                                            const v1::DefinePredicateRequest* request,
                                            v1::DefinePredicateResponse* response) override;
  grpc::ServerUnaryReactor* ListPredicates(grpc::CallbackServerContext* context,
                                           const v1::ListPredicatesRequest* request,
                                           v1::ListPredicatesResponse* response) override;
  grpc::ServerUnaryReactor* ListEntities(grpc::CallbackServerContext* context,
                                         const v1::ListEntitiesRequest* request,
                                         v1::ListEntitiesResponse* response) override;

 private:
  Store* store_;
  boost::asio::thread_pool* pool_;
  const Authorizer* auth_;
};

}  // namespace roar::server
