// The bound on open server streams (WatchAffordances and Health/Watch
// together, --max-streams): a stream holds a reactor, a change-log
// subscription and its buffers for as long as the caller keeps it open, so a
// caller that opens streams without end would otherwise grow the server
// without end. Thread-safe.
#pragma once

#include <grpcpp/support/status.h>

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>

namespace roar::server {

class StreamBudget {
 public:
  explicit StreamBudget(size_t limit) : limit_(limit) {}

  // A slot for one more stream (released when the returned handle goes), or
  // nullptr with `*refused` set to RESOURCE_EXHAUSTED when `limit` are open.
  std::shared_ptr<void> Acquire(grpc::Status* refused) {
    size_t now = open_.load(std::memory_order_relaxed);
    do {
      if (now >= limit_) {
        *refused = grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                                "too many open streams: " + std::to_string(limit_) +
                                    " are open (--max-streams); close one or retry later");
        return nullptr;
      }
    } while (!open_.compare_exchange_weak(now, now + 1, std::memory_order_acq_rel));
    return std::shared_ptr<void>(
        this, [](StreamBudget* b) { b->open_.fetch_sub(1, std::memory_order_acq_rel); });
  }

  size_t open() const { return open_.load(std::memory_order_acquire); }
  size_t limit() const { return limit_; }

 private:
  const size_t limit_;
  std::atomic<size_t> open_{0};
};

}  // namespace roar::server
