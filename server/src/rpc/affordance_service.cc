// AffordanceService: thin handlers over the read-model queries.
#include "rpc/affordance_service.h"

#include <mutex>
#include <set>

#include "rpc/unary_call.h"

namespace roar::server {
namespace {

// One watch stream. Writes one change at a time; woken by the change log.
class WatchReactor : public grpc::ServerWriteReactor<grpc::ByteBuffer>,
                     public std::enable_shared_from_this<WatchReactor> {
 public:
  WatchReactor(ChangeLog* log) : log_(log) {}

  void Begin(const v1::WatchAffordancesRequest& req, std::shared_ptr<WatchReactor> self) {
    self_ = std::move(self);  // alive until OnDone
    std::lock_guard<std::recursive_mutex> lock(mu_);
    if (!req.server_instance().empty() && req.server_instance() != log_->instance()) {
      FinishLocked(grpc::Status(grpc::StatusCode::OUT_OF_RANGE,
                                "revision of another server instance (" + req.server_instance() +
                                    "); this is " + log_->instance() +
                                    ": read the current state and watch from its revision"));
      return;
    }
    cursor_ = req.from_revision() == 0 ? log_->latest() : req.from_revision();
    std::vector<ChangePtr> probe;
    if (absl::Status s = log_->Since(cursor_, 0, &probe); !s.ok()) {
      FinishLocked(ToGrpc(s));
      return;
    }
    auto hello = std::make_shared<v1::AffordanceChange>();
    hello->set_revision(cursor_);
    hello->set_server_instance(log_->instance());
    hello->set_kind(v1::CHANGE_KIND_HELLO);
    Write(std::move(hello));
  }

  // Sends the next change if none is in flight.
  void Pump() {
    std::lock_guard<std::recursive_mutex> lock(mu_);
    PumpLocked();
  }

  void Close(const grpc::Status& status) {
    std::lock_guard<std::recursive_mutex> lock(mu_);
    if (!writing_) {
      FinishLocked(status);
    } else {
      closing_ = status;
      has_closing_ = true;
    }
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::recursive_mutex> lock(mu_);
    writing_ = false;
    current_.Clear();
    if (!ok) {
      FinishLocked(grpc::Status(grpc::StatusCode::CANCELLED, "stream closed by the client"));
      return;
    }
    if (has_closing_) {
      FinishLocked(closing_);
      return;
    }
    PumpLocked();
  }

  void OnCancel() override {
    std::lock_guard<std::recursive_mutex> lock(mu_);
    if (!writing_)
      FinishLocked(grpc::Status::CANCELLED);
    else {
      closing_ = grpc::Status::CANCELLED;
      has_closing_ = true;
    }
  }

  void OnDone() override {
    std::function<void()> done;
    {
      std::lock_guard<std::recursive_mutex> lock(mu_);
      done_ = true;
      done.swap(on_done_);
    }
    if (done) done();
    self_.reset();  // may delete this
  }

  void SetOnDone(std::function<void()> f) {
    std::lock_guard<std::recursive_mutex> lock(mu_);
    on_done_ = std::move(f);
  }

 private:
  void PumpLocked() {
    if (writing_ || finished_ || done_) return;
    std::vector<ChangePtr> next;
    if (absl::Status s = log_->Since(cursor_, 1, &next); !s.ok()) {
      // Fell so far behind that the log no longer holds the next change.
      FinishLocked(ToGrpc(s));
      return;
    }
    if (next.empty()) return;
    cursor_ = next.front()->revision();
    Write(std::move(next.front()));
  }

  void Write(ChangePtr change) {
    current_ = ToBytes(*change);
    writing_ = true;
    StartWrite(&current_);
  }

  void FinishLocked(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    Finish(status);
  }

  ChangeLog* log_;
  // Recursive: a reaction could run inline from StartWrite/Finish.
  std::recursive_mutex mu_;
  std::shared_ptr<WatchReactor> self_;
  grpc::ByteBuffer current_;  // the change in flight
  uint64_t cursor_ = 0;
  bool writing_ = false;
  bool finished_ = false;
  bool done_ = false;
  bool has_closing_ = false;
  grpc::Status closing_;
  std::function<void()> on_done_;
};

}  // namespace

// The open watch streams, woken by the change log.
struct AffordanceServiceImpl::Watchers {
  std::mutex mu;
  std::set<std::shared_ptr<WatchReactor>> open;
  bool closed = false;
};

AffordanceServiceImpl::AffordanceServiceImpl(const SnapshotHolder* holder, ChangeLog* log,
                                             QueryLimits limits, const Authorizer* auth,
                                             StreamBudget* streams, const LexicalInference* lexical)
    : holder_(holder),
      log_(log),
      limits_(limits),
      auth_(auth),
      streams_(streams),
      lexical_(lexical),
      watchers_(std::make_shared<Watchers>()) {}

AffordanceServiceImpl::~AffordanceServiceImpl() { CloseStreams(); }

namespace {

// A reply slice that borrows the cached bytes and keeps them alive.
grpc::Slice Borrow(std::shared_ptr<const std::string> bytes) {
  auto* keep = new std::shared_ptr<const std::string>(std::move(bytes));
  return grpc::Slice(
      const_cast<char*>((*keep)->data()), (*keep)->size(),
      [](void* p) { delete static_cast<std::shared_ptr<const std::string>*>(p); }, keep);
}

}  // namespace

grpc::ServerUnaryReactor* AffordanceServiceImpl::GetAffordances(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
    grpc::ByteBuffer* response) {
  auto* reactor = context->DefaultReactor();
  if (grpc::Status s = Admit(auth_, *context, Access::kRead); !s.ok()) {
    reactor->Finish(s);
    return reactor;
  }
  v1::GetAffordancesRequest req;
  if (!FromBytes(*request, &req)) {
    reactor->Finish(Malformed<v1::GetAffordancesRequest>());
    return reactor;
  }
  auto snapshot = holder_->Get();
  std::string tail;
  if (IsDefaultRequest(req)) {
    const ObjectEntry* e = snapshot->Find(req.object());
    if (e != nullptr) {
      AppendRevision(snapshot->revision, &tail);
      grpc::Slice parts[2] = {Borrow(DefaultReply(*snapshot, *e)), grpc::Slice(tail)};
      *response = grpc::ByteBuffer(parts, 2);
      reactor->Finish(grpc::Status::OK);
      return reactor;
    }
  }
  // Thresholds, known-only, an object never observed, or an error to
  // explain: build the reply.
  v1::GetAffordancesResponse resp;
  absl::Status s = server::GetAffordances(*snapshot, req, &resp, lexical_);
  if (s.ok()) {
    resp.SerializeToString(&tail);
    grpc::Slice part(tail);
    *response = grpc::ByteBuffer(&part, 1);
  }
  reactor->Finish(ToGrpc(s));
  return reactor;
}

grpc::ServerUnaryReactor* AffordanceServiceImpl::FindObjects(grpc::CallbackServerContext* context,
                                                             const grpc::ByteBuffer* request,
                                                             grpc::ByteBuffer* response) {
  return Answer<v1::FindObjectsRequest, v1::FindObjectsResponse>(
      Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto* resp) {
        return server::FindObjects(*holder_->Get(), req, limits_, resp);
      });
}

grpc::ServerUnaryReactor* AffordanceServiceImpl::FindSubstitutes(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
    grpc::ByteBuffer* response) {
  return Answer<v1::FindSubstitutesRequest, v1::FindSubstitutesResponse>(
      Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto* resp) {
        return server::FindSubstitutes(*holder_->Get(), req, limits_, resp, lexical_);
      });
}

grpc::ServerUnaryReactor* AffordanceServiceImpl::ScoreRelations(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
    grpc::ByteBuffer* response) {
  return Answer<v1::ScoreRelationsRequest, v1::ScoreRelationsResponse>(
      Admit(auth_, *context, Access::kRead), request, response,
      [this](const auto& req, auto* resp) {
        return server::ScoreRelations(*holder_->Get(), req, limits_, resp, lexical_);
      });
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* AffordanceServiceImpl::WatchAffordances(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request_bytes) {
  if (grpc::Status s = Admit(auth_, *context, Access::kRead); !s.ok()) {
    return new RefusedStream(std::move(s));
  }
  v1::WatchAffordancesRequest request;
  if (!FromBytes(*request_bytes, &request)) {
    return new RefusedStream(Malformed<v1::WatchAffordancesRequest>());
  }
  grpc::Status refused;
  std::shared_ptr<void> slot = streams_->Acquire(&refused);
  if (slot == nullptr) return new RefusedStream(std::move(refused));
  auto reactor = std::make_shared<WatchReactor>(log_);
  std::weak_ptr<WatchReactor> weak = reactor;
  std::weak_ptr<Watchers> weak_watchers = watchers_;
  int handle = log_->Subscribe([weak] {
    if (auto r = weak.lock()) r->Pump();
  });
  ChangeLog* log = log_;
  reactor->SetOnDone([weak, weak_watchers, handle, log, slot = std::move(slot)]() mutable {
    slot.reset();
    log->Unsubscribe(handle);
    if (auto w = weak_watchers.lock()) {
      std::lock_guard lock(w->mu);
      if (auto r = weak.lock()) w->open.erase(r);
    }
  });
  bool closed = false;
  {
    std::lock_guard lock(watchers_->mu);
    closed = watchers_->closed;
    if (!closed) watchers_->open.insert(reactor);
  }
  WatchReactor* raw = reactor.get();
  raw->Begin(request, reactor);
  if (closed) raw->Close(grpc::Status(grpc::StatusCode::UNAVAILABLE, "server is shutting down"));
  return raw;
}

void AffordanceServiceImpl::CloseStreams() {
  std::set<std::shared_ptr<WatchReactor>> open;
  {
    std::lock_guard lock(watchers_->mu);
    watchers_->closed = true;
    open = watchers_->open;
  }
  for (const auto& r : open) {
    r->Close(grpc::Status(grpc::StatusCode::UNAVAILABLE, "server is shutting down"));
  }
}

}  // namespace roar::server
