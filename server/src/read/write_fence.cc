// Read-your-writes marks.
#include "read/write_fence.h"

#include <charconv>

namespace roar::server {

// Seconds: 1 ms to 10 s, finest around the 50 ms a write should be served in.
WriteFence::WriteFence(std::string instance) : instance_(std::move(instance)) {
  served_.bounds = {0.001, 0.002, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.04, 0.05,
                    0.075, 0.1,   0.15,  0.2,  0.3,   0.5,  1,     2,    5,    10};
  served_.counts.assign(served_.bounds.size() + 1, 0);
}

uint64_t WriteFence::Issue() {
  std::lock_guard lock(mu_);
  uint64_t t = next_++;
  pending_.emplace(t, State{});
  return t;
}

std::string WriteFence::Payload(uint64_t token) const {
  return "mark:" + instance_ + ":" + std::to_string(token);
}

void WriteFence::Committed(uint64_t token) {
  std::lock_guard lock(mu_);
  if (auto it = pending_.find(token); it != pending_.end()) {
    it->second.committed = true;
    it->second.committed_at = std::chrono::steady_clock::now();
    if (it->second.covered) served_.Add(0);  // the feed was first
  }
}

bool WriteFence::Wait(uint64_t token, std::chrono::steady_clock::time_point until) {
  std::unique_lock lock(mu_);
  auto covered = [&] {
    auto it = pending_.find(token);
    return it == pending_.end() || it->second.covered;
  };
  bool ok = cv_.wait_until(lock, until, covered);
  if (!ok) ++timeouts_;
  auto it = pending_.find(token);
  if (!ok && it != pending_.end() && it->second.committed) {
    // Answered unserved: kept until a swap covers it, so that the histogram
    // counts when it was served (a reload covers every committed write).
    it->second.abandoned = true;
    // Bounded, should no swap come (no read model): the oldest go uncounted.
    if (++abandoned_ > kMaxAbandoned) {
      for (auto old = pending_.begin(); old != pending_.end(); ++old) {
        if (old->second.abandoned) {
          pending_.erase(old);
          --abandoned_;
          break;
        }
      }
    }
  } else if (it != pending_.end()) {
    pending_.erase(it);
  }
  return ok;
}

void WriteFence::Forget(uint64_t token) {
  std::lock_guard lock(mu_);
  pending_.erase(token);
}

std::optional<uint64_t> WriteFence::Parse(std::string_view arg) const {
  if (arg.size() <= instance_.size() || arg.substr(0, instance_.size()) != instance_ ||
      arg[instance_.size()] != ':') {
    return std::nullopt;
  }
  std::string_view digits = arg.substr(instance_.size() + 1);
  uint64_t t = 0;
  auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), t);
  if (ec != std::errc() || end != digits.data() + digits.size()) return std::nullopt;
  return t;
}

void WriteFence::Covered(const std::vector<uint64_t>& tokens) {
  if (tokens.empty()) return;
  {
    std::lock_guard lock(mu_);
    const auto now = std::chrono::steady_clock::now();
    for (uint64_t t : tokens) {
      auto it = pending_.find(t);
      if (it == pending_.end() || it->second.covered) continue;
      it->second.covered = true;
      if (it->second.committed) {
        served_.Add(std::chrono::duration<double>(now - it->second.committed_at).count());
      }
      if (it->second.abandoned) {  // nobody waits for it
        pending_.erase(it);
        --abandoned_;
      }
    }
  }
  cv_.notify_all();
}

std::vector<uint64_t> WriteFence::CommittedSoFar() const {
  std::lock_guard lock(mu_);
  std::vector<uint64_t> out;
  for (const auto& [t, s] : pending_) {
    if (s.committed && !s.covered) out.push_back(t);
  }
  return out;
}

uint64_t WriteFence::timeouts() const {
  std::lock_guard lock(mu_);
  return timeouts_;
}

LatencyHistogram WriteFence::served_latency() const {
  std::lock_guard lock(mu_);
  return served_;
}

}  // namespace roar::server
