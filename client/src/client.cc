// The ROAR client: channels, deadlines, retries, status mapping.
#include "roar/client/client.h"

#include <grpcpp/grpcpp.h>

#include <thread>

#include "absl/strings/str_cat.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpc_status.h"

namespace roar {

struct Client::Impl {
  ClientOptions options;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<grpc::health::v1::Health::Stub> health;

  // Runs `call(context)` with the deadline, retrying UNAVAILABLE with back-off.
  template <typename Call>
  absl::Status Retry(const char* method, Call&& call) {
    auto backoff = options.initial_backoff;
    absl::Status status;
    for (int attempt = 1;; ++attempt) {
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() + options.deadline);
      status = internal::FromGrpc(call(&context), method, options.address);
      if (status.code() != absl::StatusCode::kUnavailable || attempt >= options.max_attempts) {
        return status;
      }
      std::this_thread::sleep_for(backoff);
      backoff *= 2;
    }
  }
};

const char* ServingStatusName(ServingStatus status) {
  switch (status) {
    case ServingStatus::kServing:
      return "SERVING";
    case ServingStatus::kNotServing:
      return "NOT_SERVING";
    case ServingStatus::kServiceUnknown:
      return "SERVICE_UNKNOWN";
    case ServingStatus::kUnknown:
      break;
  }
  return "UNKNOWN";
}

Client::Client(ClientOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_ENABLE_RETRIES, 0);  // retries are ours, for idempotent calls only
  impl_->channel =
      grpc::CreateCustomChannel(impl_->options.address, grpc::InsecureChannelCredentials(), args);
  impl_->health = grpc::health::v1::Health::NewStub(impl_->channel);
}

Client::~Client() = default;
Client::Client(Client&&) noexcept = default;
Client& Client::operator=(Client&&) noexcept = default;

const ClientOptions& Client::options() const { return impl_->options; }

absl::StatusOr<ServingStatus> Client::Health(const std::string& service) {
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  absl::Status status = impl_->Retry("Health.Check", [&](grpc::ClientContext* ctx) {
    return impl_->health->Check(ctx, request, &response);
  });
  if (!status.ok()) return status;
  switch (response.status()) {
    case grpc::health::v1::HealthCheckResponse::SERVING:
      return ServingStatus::kServing;
    case grpc::health::v1::HealthCheckResponse::NOT_SERVING:
      return ServingStatus::kNotServing;
    case grpc::health::v1::HealthCheckResponse::SERVICE_UNKNOWN:
      return ServingStatus::kServiceUnknown;
    default:
      return ServingStatus::kUnknown;
  }
}

}  // namespace roar
