// LearnerService: thin handlers that run Learning calls on the thread pool.
#include "rpc/learner_service.h"

#include "rpc/unary_call.h"

namespace roar::server {

LearnerServiceImpl::LearnerServiceImpl(Learning* learning, boost::asio::thread_pool* pool,
                                       const Authorizer* auth)
    : learning_(learning), pool_(pool), auth_(auth) {}

grpc::ServerUnaryReactor* LearnerServiceImpl::StartTraining(grpc::CallbackServerContext* context,
                                                            const grpc::ByteBuffer* request,
                                                            grpc::ByteBuffer* response) {
  return OnPool<v1::StartTrainingRequest, v1::StartTrainingResponse>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto deadline) { return learning_->StartTraining(req, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::GetJob(grpc::CallbackServerContext* context,
                                                     const grpc::ByteBuffer* request,
                                                     grpc::ByteBuffer* response) {
  return OnPool<v1::GetJobRequest, v1::Job>(
      pool_, context, Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto deadline) { return learning_->GetJob(req, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::ListJobs(grpc::CallbackServerContext* context,
                                                       const grpc::ByteBuffer* request,
                                                       grpc::ByteBuffer* response) {
  return OnPool<v1::ListJobsRequest, v1::ListJobsResponse>(
      pool_, context, Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto deadline) { return learning_->ListJobs(req, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::CancelJob(grpc::CallbackServerContext* context,
                                                        const grpc::ByteBuffer* request,
                                                        grpc::ByteBuffer* response) {
  return OnPool<v1::CancelJobRequest, v1::Job>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto deadline) { return learning_->CancelJob(req, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::ListModels(grpc::CallbackServerContext* context,
                                                         const grpc::ByteBuffer* request,
                                                         grpc::ByteBuffer* response) {
  return OnPool<v1::ListModelsRequest, v1::ListModelsResponse>(
      pool_, context, Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto deadline) { return learning_->ListModels(req, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::ActivateModel(grpc::CallbackServerContext* context,
                                                            const grpc::ByteBuffer* request,
                                                            grpc::ByteBuffer* response) {
  return OnPool<v1::ActivateModelRequest, v1::Model>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto deadline) { return learning_->ActivateModel(req, deadline); });
}

grpc::ServerUnaryReactor* LearnerServiceImpl::RollbackModel(grpc::CallbackServerContext* context,
                                                            const grpc::ByteBuffer* request,
                                                            grpc::ByteBuffer* response) {
  return OnPool<v1::RollbackModelRequest, v1::Model>(
      pool_, context, Admit(auth_, *context, Access::kAdmin), request, response,
      [this](const auto& req, auto deadline) { return learning_->RollbackModel(req, deadline); });
}

}  // namespace roar::server
