// Recent changes of the read model, kept for WatchAffordances streams.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "roar/v1/affordance.pb.h"

namespace roar::server {

using ChangePtr = std::shared_ptr<const v1::AffordanceChange>;

// A change as it is appended: its header (revision, kind, object, ...) and
// what fills in the rest (an object's affordances) when a watcher first
// reads it; empty when the header is the whole change. Building the body
// only when read keeps it off the change feed, which applies changes while
// writers wait for them (read-your-writes), and costs nothing when nobody
// watches.
struct PendingChange {
  ChangePtr change;
  std::function<void(v1::AffordanceChange*)> body;
};

// A bounded, ordered log of changes with increasing revisions, and the
// subscribers to wake when it grows. Thread-safe.
class ChangeLog {
 public:
  // Keeps the newest `capacity` changes; `instance` names this server
  // instance in every change (revisions belong to it).
  ChangeLog(size_t capacity, std::string instance);

  // Appends changes whose revisions follow latest() in order, then wakes
  // the subscribers.
  void Append(std::vector<ChangePtr> changes);
  void Append(std::vector<PendingChange> changes);
  // Sets the revision of the state loaded before any change (start-up).
  void SetBase(uint64_t revision);
  // Up to `max` changes with revision > after, bodies built (outside the
  // lock, once per change). OUT_OF_RANGE if changes after `after` are no
  // longer kept, or `after` is in the future.
  absl::Status Since(uint64_t after, size_t max, std::vector<ChangePtr>* out) const;
  // Revision of the newest change (or of the base state).
  uint64_t latest() const;
  const std::string& instance() const { return instance_; }

  // Calls `wake` after every Append, outside the lock. Returns a handle.
  int Subscribe(std::function<void()> wake);
  void Unsubscribe(int handle);

 private:
  const size_t capacity_;
  const std::string instance_;
  mutable std::mutex mu_;
  // One logged change; its body is built by the first reader.
  class Entry {
   public:
    Entry(ChangePtr change, std::function<void(v1::AffordanceChange*)> body)
        : revision_(change->revision()), change_(std::move(change)), body_(std::move(body)) {}
    uint64_t revision() const { return revision_; }
    ChangePtr Get();

   private:
    const uint64_t revision_;
    std::once_flag built_;
    ChangePtr change_;
    std::function<void(v1::AffordanceChange*)> body_;
  };
  absl::Status SinceLocked(uint64_t after, size_t max,
                           std::vector<std::shared_ptr<Entry>>* out) const;
  std::deque<std::shared_ptr<Entry>> changes_;
  uint64_t latest_ = 0;
  int next_handle_ = 1;
  std::map<int, std::function<void()>> subscribers_;
};

}  // namespace roar::server
