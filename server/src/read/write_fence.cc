// Read-your-writes marks.
#include "read/write_fence.h"

#include <charconv>

namespace roar::server {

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
  if (auto it = pending_.find(token); it != pending_.end()) it->second.committed = true;
}

bool WriteFence::Wait(uint64_t token, std::chrono::steady_clock::time_point until) {
  std::unique_lock lock(mu_);
  auto covered = [&] {
    auto it = pending_.find(token);
    return it == pending_.end() || it->second.covered;
  };
  bool ok = cv_.wait_until(lock, until, covered);
  if (!ok) ++timeouts_;
  pending_.erase(token);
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
    for (uint64_t t : tokens) {
      if (auto it = pending_.find(t); it != pending_.end()) it->second.covered = true;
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

}  // namespace roar::server
