// LearnerService: thin handlers that run Learning calls on the thread pool.
#include "learner_service.h"

#include "grpc_util.h"

namespace roar::server {

LearnerServiceImpl::LearnerServiceImpl(Learning* learning, boost::asio::thread_pool* pool,
                                       const Authorizer* auth)
    : learning_(learning), pool_(pool), auth_(auth) {}

grpc::ServerUnaryReactor* LearnerServiceImpl::StartTraining(grpc::CallbackServerContext* context,
                                                            const v1::StartTrainingRequest* request,
                                                            v1::StartTrainingResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return learning_->StartTraining(*request, deadline);
  });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::GetJob(grpc::CallbackServerContext* context,
                                                     const v1::GetJobRequest* request,
                                                     v1::Job* response) {
  if (auto* denied = Deny(auth_, context, Access::kRead)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return learning_->GetJob(*request, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::ListJobs(grpc::CallbackServerContext* context,
                                                       const v1::ListJobsRequest* request,
                                                       v1::ListJobsResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kRead)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return learning_->ListJobs(*request, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::CancelJob(grpc::CallbackServerContext* context,
                                                        const v1::CancelJobRequest* request,
                                                        v1::Job* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response,
                [this, request](auto deadline) { return learning_->CancelJob(*request, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::ListModels(grpc::CallbackServerContext* context,
                                                         const v1::ListModelsRequest* request,
                                                         v1::ListModelsResponse* response) {
  if (auto* denied = Deny(auth_, context, Access::kRead)) return denied;
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return learning_->ListModels(*request, deadline);
  });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::ActivateModel(grpc::CallbackServerContext* context,
                                                            const v1::ActivateModelRequest* request,
                                                            v1::Model* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return learning_->ActivateModel(*request, deadline);
  });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::RollbackModel(grpc::CallbackServerContext* context,
                                                            const v1::RollbackModelRequest* request,
                                                            v1::Model* response) {
  if (auto* denied = Deny(auth_, context, Access::kAdmin)) return denied;
  return OnPool(pool_, context, response, [this, request](auto deadline) {
    return learning_->RollbackModel(*request, deadline);
  });
}

}  // namespace roar::server
