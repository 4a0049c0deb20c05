// A gRPC message allocator that puts a call's request and response on one
// protobuf arena: one allocation per call instead of one per message, string
// and repeated field.
#pragma once

#include <google/protobuf/arena.h>
#include <grpcpp/support/message_allocator.h>

namespace roar::server {

template <typename Request, typename Response>
class ArenaAllocator final : public grpc::MessageAllocator<Request, Response> {
 public:
  // `initial_block` bytes are reserved up front for each call's arena.
  explicit ArenaAllocator(size_t initial_block = 16 << 10) : initial_block_(initial_block) {}

  grpc::MessageHolder<Request, Response>* AllocateMessages() override {
    return new Holder(initial_block_);
  }

 private:
  class Holder final : public grpc::MessageHolder<Request, Response> {
   public:
    explicit Holder(size_t initial_block) : arena_(Options(initial_block)) {
      this->set_request(google::protobuf::Arena::CreateMessage<Request>(&arena_));
      this->set_response(google::protobuf::Arena::CreateMessage<Response>(&arena_));
    }
    void Release() override { delete this; }

   private:
    static google::protobuf::ArenaOptions Options(size_t initial_block) {
      google::protobuf::ArenaOptions o;
      o.start_block_size = initial_block;
      o.max_block_size = 1 << 20;
      return o;
    }
    google::protobuf::Arena arena_;
  };
  size_t initial_block_;
};

}  // namespace roar::server
