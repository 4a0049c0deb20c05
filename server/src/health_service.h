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

namespace roar::server {

class HealthServiceImpl final : public grpc::health::v1::Health::CallbackService {
 public:
  HealthServiceImpl();
  ~HealthServiceImpl() override;

  // Sets the status of `service` ("": the server as a whole); a service never
  // set is SERVICE_UNKNOWN to Watch and NOT_FOUND to Check.
  void Set(const std::string& service, bool serving);
  // Every Watch stream ends (OK) once it has sent the current status; later
  // streams get that status and end at once.
  void CloseStreams();

  grpc::ServerUnaryReactor* Check(grpc::CallbackServerContext* context,
                                  const grpc::health::v1::HealthCheckRequest* request,
                                  grpc::health::v1::HealthCheckResponse* response) override;
  grpc::ServerWriteReactor<grpc::health::v1::HealthCheckResponse>* Watch(
      grpc::CallbackServerContext* context,
      const grpc::health::v1::HealthCheckRequest* request) override;

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace roar::server
