// LearnerService (roar.v1): training jobs and model administration, run on
// the database thread pool so that gRPC threads never wait; training itself
// runs on the learning thread.
#pragma once

#include "rpc/auth.h"
#include "learning/learning.h"
#include "roar/v1/learner.grpc.pb.h"

namespace boost::asio {
class thread_pool;
}

namespace roar::server {

// Every method is raw (unary_call.h), so that malformed request bytes get
// INVALID_ARGUMENT naming the message.
using LearnerServiceBase = v1::LearnerService::WithRawCallbackMethod_StartTraining<
    v1::LearnerService::WithRawCallbackMethod_GetJob<
        v1::LearnerService::WithRawCallbackMethod_ListJobs<
            v1::LearnerService::WithRawCallbackMethod_CancelJob<
                v1::LearnerService::WithRawCallbackMethod_ListModels<
                    v1::LearnerService::WithRawCallbackMethod_ActivateModel<
                        v1::LearnerService::WithRawCallbackMethod_RollbackModel<
                            v1::LearnerService::CallbackService>>>>>>>;

class LearnerServiceImpl final : public LearnerServiceBase {
 public:
  // `auth` decides who may call (reads: reader; training and models: admin).
  LearnerServiceImpl(Learning* learning, boost::asio::thread_pool* pool, const Authorizer* auth);

  grpc::ServerUnaryReactor* StartTraining(grpc::CallbackServerContext* context,
                                          const grpc::ByteBuffer* request,
                                          grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetJob(grpc::CallbackServerContext* context,
                                   const grpc::ByteBuffer* request,
                                   grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListJobs(grpc::CallbackServerContext* context,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* CancelJob(grpc::CallbackServerContext* context,
                                      const grpc::ByteBuffer* request,
                                      grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListModels(grpc::CallbackServerContext* context,
                                       const grpc::ByteBuffer* request,
                                       grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ActivateModel(grpc::CallbackServerContext* context,
                                          const grpc::ByteBuffer* request,
                                          grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* RollbackModel(grpc::CallbackServerContext* context,
                                          const grpc::ByteBuffer* request,
                                          grpc::ByteBuffer* response) override;

 private:
  Learning* learning_;
  boost::asio::thread_pool* pool_;
  const Authorizer* auth_;
};

}  // namespace roar::server
