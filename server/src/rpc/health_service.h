// grpc.health.v1.Health: the serving status of the server ("") and of each
// of its services, by Check and by Watch streams that hear every change. The
// server owns it (rather than gRPC's default service) so that a drain can say
// NOT_SERVING while calls are still accepted and then end every Watch stream,
// which would otherwise hold the drain open until its deadline.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "grpc/health/v1/health.grpc.pb.h"
#include "rpc/stream_budget.h"

namespace roar::server {

// Both methods are raw (unary_call.h), so that malformed request bytes get
// INVALID_ARGUMENT naming the message.
using HealthServiceBase = grpc::health::v1::Health::WithRawCallbackMethod_Check<
    grpc::health::v1::Health::WithRawCallbackMethod_Watch<
        grpc::health::v1::Health::CallbackService>>;

class HealthServiceImpl final : public HealthServiceBase {
 public:
  // `streams` bounds the open Watch streams (with the watch streams').
  explicit HealthServiceImpl(StreamBudget* streams);
  ~HealthServiceImpl() override;

  // Sets the status of `service` ("": the server as a whole); a service never
  // set is SERVICE_UNKNOWN to Watch and NOT_FOUND to Check.
  void Set(const std::string& service, bool serving);
  // Every Watch stream ends (OK) once it has sent the current status; later
  // streams get that status and end at once.
  void CloseStreams();

  grpc::ServerUnaryReactor* Check(grpc::CallbackServerContext* context,
                                  const grpc::ByteBuffer* request,
                                  grpc::ByteBuffer* response) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* Watch(grpc::CallbackServerContext* context,
                                                    const grpc::ByteBuffer* request) override;

  struct State;

 private:
  std::shared_ptr<State> state_;
  StreamBudget* streams_;
};

}  // namespace roar::server
