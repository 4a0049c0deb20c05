// Unary calls served from their raw bytes. gRPC's typed callback handlers
// answer a request whose bytes do not parse with UNIMPLEMENTED and an empty
// message, before any server code runs; the services register every method
// raw instead, parse the bytes here and answer INVALID_ARGUMENT naming the
// message. A call's request and response live on one protobuf arena.
#pragma once

#include <google/protobuf/arena.h>
#include <grpcpp/server_context.h>
#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/server_callback.h>

#include <boost/asio/post.hpp>
#include <boost/asio/thread_pool.hpp>
#include <string>
#include <utility>

#include "rpc/grpc_util.h"

namespace roar::server {

// `message`'s wire bytes, in one slice.
inline grpc::ByteBuffer ToBytes(const google::protobuf::MessageLite& message) {
  grpc::Slice bytes(message.ByteSizeLong());
  message.SerializeWithCachedSizesToArray(const_cast<uint8_t*>(bytes.begin()));
  return grpc::ByteBuffer(&bytes, 1);
}

// Parses `in` into `message`; false when the bytes are not one.
inline bool FromBytes(const grpc::ByteBuffer& in, google::protobuf::MessageLite* message) {
  grpc::Slice flat;
  return in.DumpToSingleSlice(&flat).ok() &&
         message->ParseFromArray(flat.begin(), static_cast<int>(flat.size()));
}

// The status for request bytes that are not a `T`.
template <typename T>
grpc::Status Malformed() {
  return grpc::Status(
      grpc::StatusCode::INVALID_ARGUMENT,
      "malformed request: the bytes are not a valid " + T::descriptor()->full_name() + " message");
}

// A raw server stream refused before it starts (token, malformed request,
// stream budget); deletes itself when done.
class RefusedStream final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  explicit RefusedStream(grpc::Status status) { Finish(std::move(status)); }
  void OnDone() override { delete this; }
};

// One call: its messages, and the reactor that answers it. Deletes itself
// when gRPC is done with the call.
template <typename Request, typename Response>
class UnaryCall final : public grpc::ServerUnaryReactor {
 public:
  explicit UnaryCall(grpc::ByteBuffer* out)
      : arena_(Options()),
        request_(google::protobuf::Arena::CreateMessage<Request>(&arena_)),
        response_(google::protobuf::Arena::CreateMessage<Response>(&arena_)),
        out_(out) {}

  const Request& request() const { return *request_; }
  Response* response() { return response_; }

  // False (and the call answered INVALID_ARGUMENT) when `in` is not a Request.
  bool Parse(const grpc::ByteBuffer& in) {
    if (FromBytes(in, request_)) return true;
    Reply(Malformed<Request>());
    return false;
  }

  // Serialises the response when `status` is OK, then finishes the call.
  void Reply(const grpc::Status& status) {
    if (status.ok()) *out_ = ToBytes(*response_);
    Finish(status);
  }

  void OnDone() override { delete this; }

 private:
  static google::protobuf::ArenaOptions Options() {
    google::protobuf::ArenaOptions o;
    o.start_block_size = 16 << 10;
    o.max_block_size = 1 << 20;
    return o;
  }
  google::protobuf::Arena arena_;
  Request* request_;
  Response* response_;
  grpc::ByteBuffer* out_;
};

// Admits (`admitted` OK) and parses the call, then answers it at once with
// `serve(request, response) -> absl::Status`.
template <typename Request, typename Response, typename Serve>
grpc::ServerUnaryReactor* Answer(const grpc::Status& admitted, const grpc::ByteBuffer* in,
                                 grpc::ByteBuffer* out, Serve serve) {
  auto* call = new UnaryCall<Request, Response>(out);
  if (!admitted.ok()) {
    call->Reply(admitted);
  } else if (call->Parse(*in)) {
    call->Reply(ToGrpc(serve(call->request(), call->response())));
  }
  return call;
}

// Admits and parses the call, then runs `serve(request, deadline) ->
// StatusOr<Response>` on the pool (blocking database work never runs on gRPC
// threads) and answers with its result.
template <typename Request, typename Response, typename Serve>
grpc::ServerUnaryReactor* OnPool(boost::asio::thread_pool* pool,
                                 grpc::CallbackServerContext* context, const grpc::Status& admitted,
                                 const grpc::ByteBuffer* in, grpc::ByteBuffer* out, Serve serve) {
  auto* call = new UnaryCall<Request, Response>(out);
  if (!admitted.ok()) {
    call->Reply(admitted);
    return call;
  }
  if (!call->Parse(*in)) return call;
  auto deadline = EffectiveDeadline(context->deadline());
  boost::asio::post(*pool, [call, deadline, serve = std::move(serve)]() mutable {
    auto result = serve(call->request(), deadline);
    if (result.ok()) *call->response() = std::move(*result);
    call->Reply(ToGrpc(result.status()));
  });
  return call;
}

}  // namespace roar::server
