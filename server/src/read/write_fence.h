// Read-your-writes: a write transaction of this server NOTIFYs a mark of its
// own; once the change feed has swapped in the snapshot built from the
// notifications up to that mark, the write is served, and the write's
// caller, which waits for that before it answers, reads what it wrote.
// PostgreSQL delivers notifications in commit order, each transaction's
// together, so the snapshot that covers a mark covers everything its
// transaction committed.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "roar/server/latency_histogram.h"

namespace roar::server {

class WriteFence {
 public:
  // `instance` tells this server's marks from other servers' on the channel.
  explicit WriteFence(std::string instance);

  // A new token for a write about to start, and its payload
  // ("mark:<instance>:<token>"), to NOTIFY inside the write's transaction.
  uint64_t Issue();
  std::string Payload(uint64_t token) const;
  // The write committed (the feed may cover it before or after this call).
  void Committed(uint64_t token);
  // Waits until the read model covers `token` or `until` passes; true if it
  // is covered. Forgets the token, or, for a committed write not yet
  // covered, keeps it until a swap covers it (CommittedSoFar lists it).
  bool Wait(uint64_t token, std::chrono::steady_clock::time_point until);
  // The write failed: forgets the token.
  void Forget(uint64_t token);

  // The feed's side. The token of a mark payload's argument (after "mark:")
  // if it is this server's.
  std::optional<uint64_t> Parse(std::string_view arg) const;
  // The current snapshot covers these tokens.
  void Covered(const std::vector<uint64_t>& tokens);
  // Tokens committed and not yet covered: a full load that starts now covers
  // them (taken before it starts).
  std::vector<uint64_t> CommittedSoFar() const;

  // Writes whose wait ended before the snapshot covered them.
  uint64_t timeouts() const;
  // Commit -> served of this server's writes: from Committed() to the swap
  // that covered the write (0 when the feed covered it first), also for a
  // write whose wait ended first (counted once it is served).
  LatencyHistogram served_latency() const;

 private:
  struct State {
    bool committed = false;
    bool covered = false;
    bool abandoned = false;  // its wait ended first: erased once covered
    std::chrono::steady_clock::time_point committed_at;
  };
  const std::string instance_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  uint64_t next_ = 1;
  std::map<uint64_t, State> pending_;
  uint64_t timeouts_ = 0;
  static constexpr size_t kMaxAbandoned = 100000;
  size_t abandoned_ = 0;  // committed writes answered unserved, not yet covered
  LatencyHistogram served_;
};

}  // namespace roar::server
