// KnowledgeService (roar.v1): writes and administration, run on the store's
// thread pool so that gRPC threads never wait on the database.
#pragma once

#include "rpc/auth.h"
#include "roar/v1/knowledge.grpc.pb.h"
#include "db/store.h"

namespace boost::asio {
class thread_pool;
}

namespace roar::server {

// Every method is raw (unary_call.h), so that malformed request bytes get
// INVALID_ARGUMENT naming the message.
using KnowledgeServiceBase = v1::KnowledgeService::WithRawCallbackMethod_Observe<
    v1::KnowledgeService::WithRawCallbackMethod_SetFeatures<
        v1::KnowledgeService::WithRawCallbackMethod_GetFeatures<
            v1::KnowledgeService::WithRawCallbackMethod_DefinePredicate<
                v1::KnowledgeService::WithRawCallbackMethod_ListPredicates<
                    v1::KnowledgeService::WithRawCallbackMethod_ListEntities<
                        v1::KnowledgeService::CallbackService>>>>>>;

class KnowledgeServiceImpl final : public KnowledgeServiceBase {
 public:
  KnowledgeServiceImpl(Store* store, boost::asio::thread_pool* pool, const Authorizer* auth);

  grpc::ServerUnaryReactor* Observe(grpc::CallbackServerContext* context,
                                    const grpc::ByteBuffer* request,
                                    grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* SetFeatures(grpc::CallbackServerContext* context,
                                        const grpc::ByteBuffer* request,
                                        grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetFeatures(grpc::CallbackServerContext* context,
                                        const grpc::ByteBuffer* request,
                                        grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* DefinePredicate(grpc::CallbackServerContext* context,
                                            const grpc::ByteBuffer* request,
                                            grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListPredicates(grpc::CallbackServerContext* context,
                                           const grpc::ByteBuffer* request,
                                           grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListEntities(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;

 private:
  Store* store_;
  boost::asio::thread_pool* pool_;
  const Authorizer* auth_;
};

}  // namespace roar::server
