// The change log behind WatchAffordances.
#include "read/change_log.h"

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"

namespace roar::server {

ChangeLog::ChangeLog(size_t capacity, std::string instance)
    : capacity_(capacity == 0 ? 1 : capacity), instance_(std::move(instance)) {}

void ChangeLog::SetBase(uint64_t revision) {
  std::lock_guard lock(mu_);
  if (changes_.empty()) latest_ = revision;
}

ChangePtr ChangeLog::Entry::Get() {
  std::call_once(built_, [this] {
    if (!body_) return;
    auto built = std::make_shared<v1::AffordanceChange>(*change_);  // the header
    body_(built.get());
    change_ = std::move(built);
    body_ = nullptr;  // and what it held
  });
  return change_;
}

void ChangeLog::Append(std::vector<ChangePtr> changes) {
  std::vector<PendingChange> ready;
  ready.reserve(changes.size());
  for (auto& c : changes) ready.push_back(PendingChange{std::move(c), nullptr});
  Append(std::move(ready));
}

void ChangeLog::Append(std::vector<PendingChange> changes) {
  if (changes.empty()) return;
  std::vector<std::function<void()>> wake;
  {
    std::lock_guard lock(mu_);
    for (auto& c : changes) {
      latest_ = c.change->revision();
      changes_.push_back(std::make_shared<Entry>(std::move(c.change), std::move(c.body)));
      if (changes_.size() > capacity_) changes_.pop_front();
    }
    for (const auto& [h, f] : subscribers_) wake.push_back(f);
  }
  for (auto& f : wake) f();
}

absl::Status ChangeLog::Since(uint64_t after, size_t max, std::vector<ChangePtr>* out) const {
  std::vector<std::shared_ptr<Entry>> wanted;
  {
    std::lock_guard lock(mu_);
    ROAR_RETURN_IF_ERROR(SinceLocked(after, max, &wanted));
  }
  for (const auto& e : wanted) out->push_back(e->Get());
  return absl::OkStatus();
}

absl::Status ChangeLog::SinceLocked(uint64_t after, size_t max,
                                    std::vector<std::shared_ptr<Entry>>* out) const {
  if (after > latest_) {
    return absl::OutOfRangeError(
        absl::StrCat("revision ", after, " is newer than this server's (", latest_, ")"));
  }
  uint64_t oldest = changes_.empty() ? latest_ + 1 : changes_.front()->revision();
  if (after + 1 < oldest) {
    return absl::OutOfRangeError(absl::StrCat(
        "revision ", after, " is too old: this server keeps changes from revision ", oldest,
        " on; read the current state (GetAffordances) and watch from revision ", latest_));
  }
  // Revisions are consecutive, so the first wanted change sits at an offset.
  size_t start = static_cast<size_t>(after + 1 - oldest);
  for (size_t i = start; i < changes_.size() && out->size() < max; ++i) out->push_back(changes_[i]);
  return absl::OkStatus();
}

uint64_t ChangeLog::latest() const {
  std::lock_guard lock(mu_);
  return latest_;
}

int ChangeLog::Subscribe(std::function<void()> wake) {
  std::lock_guard lock(mu_);
  int h = next_handle_++;
  subscribers_.emplace(h, std::move(wake));
  return h;
}

void ChangeLog::Unsubscribe(int handle) {
  std::lock_guard lock(mu_);
  subscribers_.erase(handle);
}

}  // namespace roar::server
