// The health service (health_service.h).
#include "rpc/health_service.h"

#include <set>
#include <utility>

#include "rpc/unary_call.h"

namespace roar::server {

using grpc::health::v1::HealthCheckRequest;
using grpc::health::v1::HealthCheckResponse;

namespace {

class HealthWatch;

}  // namespace

struct HealthServiceImpl::State {
  std::mutex mu;
  std::map<std::string, HealthCheckResponse::ServingStatus> status;
  std::set<std::shared_ptr<HealthWatch>> open;
  bool closed = false;

  HealthCheckResponse::ServingStatus Of(const std::string& service) {
    std::lock_guard lock(mu);
    auto it = status.find(service);
    return it == status.end() ? HealthCheckResponse::SERVICE_UNKNOWN : it->second;
  }
};

namespace {

// One Watch stream: writes the service's status whenever it differs from the
// last one written, one write at a time.
class HealthWatch : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  HealthWatch(std::string service, std::shared_ptr<HealthServiceImpl::State> state,
              std::shared_ptr<void> slot)
      : service_(std::move(service)), state_(std::move(state)), slot_(std::move(slot)) {}

  void Begin(std::shared_ptr<HealthWatch> self) {
    std::lock_guard lock(mu_);
    self_ = std::move(self);  // alive until OnDone
    PumpLocked();
  }
  // The status may have changed.
  void Pump() {
    std::lock_guard lock(mu_);
    PumpLocked();
  }
  // Ends the stream once the current status is written.
  void Close() {
    std::lock_guard lock(mu_);
    closing_ = true;
    PumpLocked();
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard lock(mu_);
    writing_ = false;
    if (!ok) {
      FinishLocked(grpc::Status(grpc::StatusCode::CANCELLED, "stream closed by the client"));
      return;
    }
    PumpLocked();
  }
  void OnCancel() override {
    std::lock_guard lock(mu_);
    cancelled_ = true;
    if (!writing_) FinishLocked(grpc::Status::CANCELLED);
  }
  void OnDone() override {
    std::shared_ptr<HealthWatch> self;
    {
      std::lock_guard lock(mu_);
      self.swap(self_);
    }
    {
      std::lock_guard lock(state_->mu);
      state_->open.erase(self);
    }
    self.reset();  // may delete this
  }

 private:
  void PumpLocked() {
    if (writing_ || finished_) return;
    if (cancelled_) {
      FinishLocked(grpc::Status::CANCELLED);
      return;
    }
    const auto now = state_->Of(service_);
    if (!sent_any_ || now != sent_) {
      HealthCheckResponse response;
      response.set_status(now);
      bytes_ = ToBytes(response);
      sent_ = now;
      sent_any_ = true;
      writing_ = true;
      StartWrite(&bytes_);
      return;
    }
    if (closing_) FinishLocked(grpc::Status::OK);
  }
  void FinishLocked(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    Finish(status);
  }

  const std::string service_;
  const std::shared_ptr<HealthServiceImpl::State> state_;
  const std::shared_ptr<void> slot_;  // in the stream budget, while open
  // Recursive: a reaction could run inline from StartWrite/Finish.
  std::recursive_mutex mu_;
  std::shared_ptr<HealthWatch> self_;
  grpc::ByteBuffer bytes_;  // the status in flight
  HealthCheckResponse::ServingStatus sent_ = HealthCheckResponse::UNKNOWN;
  bool sent_any_ = false, writing_ = false, finished_ = false, closing_ = false, cancelled_ = false;
};

}  // namespace

HealthServiceImpl::HealthServiceImpl(StreamBudget* streams)
    : state_(std::make_shared<State>()), streams_(streams) {}

HealthServiceImpl::~HealthServiceImpl() { CloseStreams(); }

void HealthServiceImpl::Set(const std::string& service, bool serving) {
  std::set<std::shared_ptr<HealthWatch>> open;
  {
    std::lock_guard lock(state_->mu);
    state_->status[service] =
        serving ? HealthCheckResponse::SERVING : HealthCheckResponse::NOT_SERVING;
    open = state_->open;
  }
  for (const auto& w : open) w->Pump();
}

void HealthServiceImpl::CloseStreams() {
  std::set<std::shared_ptr<HealthWatch>> open;
  {
    std::lock_guard lock(state_->mu);
    state_->closed = true;
    open = state_->open;
  }
  for (const auto& w : open) w->Close();
}

grpc::ServerUnaryReactor* HealthServiceImpl::Check(grpc::CallbackServerContext* /*context*/,
                                                   const grpc::ByteBuffer* request,
                                                   grpc::ByteBuffer* response) {
  return Answer<HealthCheckRequest, HealthCheckResponse>(
      grpc::Status::OK, request, response, [this](const auto& req, auto* resp) {
        const auto status = state_->Of(req.service());
        if (status == HealthCheckResponse::SERVICE_UNKNOWN) {
          return absl::NotFoundError("unknown service '" + req.service() + "'");
        }
        resp->set_status(status);
        return absl::OkStatus();
      });
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* HealthServiceImpl::Watch(
    grpc::CallbackServerContext* /*context*/, const grpc::ByteBuffer* request_bytes) {
  HealthCheckRequest request;
  if (!FromBytes(*request_bytes, &request)) {
    return new RefusedStream(Malformed<HealthCheckRequest>());
  }
  grpc::Status refused;
  std::shared_ptr<void> slot = streams_->Acquire(&refused);
  if (slot == nullptr) return new RefusedStream(std::move(refused));
  auto watch = std::make_shared<HealthWatch>(request.service(), state_, std::move(slot));
  bool closed = false;
  {
    std::lock_guard lock(state_->mu);
    closed = state_->closed;
    state_->open.insert(watch);
  }
  HealthWatch* raw = watch.get();
  raw->Begin(watch);
  if (closed) raw->Close();
  return raw;
}

}  // namespace roar::server
