// LearnerService (roar.v1): training jobs and model administration, run on
// the database thread pool so that gRPC threads never wait; training itself
// runs on the learning thread.
#pragma once

#include "auth.h"
#include "learning.h"
#include "roar/v1/learner.grpc.pb.h"

namespace boost::asio {
class thread_pool;
}

namespace roar::server {

class LearnerServiceImpl final : public v1::LearnerService::CallbackService {
 public:
  // `auth` decides who may call (reads: reader; training and models: admin).
  LearnerServiceImpl(Learning* learning, boost::asio::thread_pool* pool, const Authorizer* auth);

  grpc::ServerUnaryReactor* StartTraining(grpc::CallbackServerContext* context,
                                          const v1::StartTrainingRequest* request,
                                          v1::StartTrainingResponse* response) override;
  grpc::ServerUnaryReactor* GetJob(grpc::CallbackServerContext* context,
                                   const v1::GetJobRequest* request, v1::Job* response) override;
  grpc::ServerUnaryReactor* ListJobs(grpc::CallbackServerContext* context,
                                     const v1::ListJobsRequest* request,
                                     v1::ListJobsResponse* response) override;
  grpc::ServerUnaryReactor* CancelJob(grpc::CallbackServerContext* context,
                                      const v1::CancelJobRequest* request,
                                      v1::Job* response) override;
  grpc::ServerUnaryReactor* ListModels(grpc::CallbackServerContext* context,
                                       const v1::ListModelsRequest* request,
                                       v1::ListModelsResponse* response) override;
  grpc::ServerUnaryReactor* ActivateModel(grpc::CallbackServerContext* context,
                                          const v1::ActivateModelRequest* request,
                                          v1::Model* response) override;
  grpc::ServerUnaryReactor* RollbackModel(grpc::CallbackServerContext* context,
                                          const v1::RollbackModelRequest* request,
                                          v1::Model* response) override;

 private:
  Learning* learning_;
  boost::asio::thread_pool* pool_;
  const Authorizer* auth_;
};

}  // namespace roar::server
