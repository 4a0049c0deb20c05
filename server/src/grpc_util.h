// Small helpers between absl::Status and gRPC for the services.
#pragma once

#include <grpcpp/server_context.h>
#include <grpcpp/support/server_callback.h>
#include <grpcpp/support/status.h>

#include <boost/asio/post.hpp>
#include <boost/asio/thread_pool.hpp>
#include <chrono>

#include "absl/status/status.h"

namespace roar::server {

// The same canonical code and message.
inline grpc::Status ToGrpc(const absl::Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

// The deadline a handler works to: the client's, capped at `cap` from now.
inline std::chrono::system_clock::time_point EffectiveDeadline(
    std::chrono::system_clock::time_point client,
    std::chrono::seconds cap = std::chrono::seconds(60)) {
  auto limit = std::chrono::system_clock::now() + cap;
  return client < limit ? client : limit;
}

// Runs `call(deadline)` -> StatusOr<Response> on the pool (blocking database
// work never runs on gRPC threads) and finishes the RPC with its result.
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

}  // namespace roar::server
