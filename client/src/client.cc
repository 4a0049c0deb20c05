// The ROAR client: channels, deadlines, retries, status mapping.
#include "roar/client/client.h"

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpc_status.h"
#include "roar/v1/affordance.grpc.pb.h"
#include "roar/v1/knowledge.grpc.pb.h"
#include "roar/v1/learner.grpc.pb.h"
#include "roar/v1/sites.grpc.pb.h"
#include "roar/v1/tokens.grpc.pb.h"

namespace roar {

struct Client::Impl {
  ClientOptions options;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<grpc::health::v1::Health::Stub> health;
  std::unique_ptr<v1::AffordanceService::Stub> affordances;
  std::unique_ptr<v1::KnowledgeService::Stub> knowledge;
  std::unique_ptr<v1::SiteService::Stub> sites;
  std::unique_ptr<v1::LearnerService::Stub> learner;
  std::unique_ptr<v1::TokenService::Stub> tokens;

  // Runs `call(context)` with the deadline, retrying UNAVAILABLE with back-off.
  // `deadline` (when longer) replaces options.deadline.
  template <typename Call>
  absl::Status Retry(const char* method, Call&& call,
                     std::chrono::milliseconds deadline = std::chrono::milliseconds(0)) {
    auto backoff = options.initial_backoff;
    absl::Status status;
    const auto each = std::max(deadline, options.deadline);
    for (int attempt = 1;; ++attempt) {
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() + each);
      if (!options.token.empty()) context.AddMetadata("authorization", "Bearer " + options.token);
      status = internal::FromGrpc(call(&context), method, options.address);
      if (status.code() != absl::StatusCode::kUnavailable || attempt >= options.max_attempts) {
        return status;
      }
      std::this_thread::sleep_for(backoff);
      backoff *= 2;
    }
  }

  template <typename Response, typename Stub, typename Request, typename Method>
  absl::StatusOr<Response> Unary(
      const char* name, Stub& stub, const Request& request, Method method,
      std::chrono::milliseconds deadline = std::chrono::milliseconds(0)) {
    Response response;
    absl::Status s = Retry(
        name,
        [&](grpc::ClientContext* ctx) {
          response.Clear();
          return ((*stub).*method)(ctx, request, &response);
        },
        deadline);
    if (!s.ok()) return s;
    return response;
  }
};

namespace {

class GrpcChangeStream final : public ChangeStream {
 public:
  GrpcChangeStream(v1::AffordanceService::Stub* stub, const v1::WatchAffordancesRequest& request,
                   std::string address, const std::string& token)
      : address_(std::move(address)) {
    if (!token.empty()) context_.AddMetadata("authorization", "Bearer " + token);
    reader_ = stub->WatchAffordances(&context_, request);
  }
  bool Next(v1::AffordanceChange* change) override { return reader_->Read(change); }
  void Cancel() override { context_.TryCancel(); }
  absl::Status Finish() override {
    return internal::FromGrpc(reader_->Finish(), "WatchAffordances", address_);
  }

 private:
  std::string address_;
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReader<v1::AffordanceChange>> reader_;
};

}  // namespace

const char* ServingStatusName(ServingStatus status) {
  switch (status) {
    case ServingStatus::kServing:
      return "SERVING";
    case ServingStatus::kNotServing:
      return "NOT_SERVING";
    case ServingStatus::kServiceUnknown:
      return "SERVICE_UNKNOWN";
    case ServingStatus::kUnknown:
      break;
  }
  return "UNKNOWN";
}

std::string NewRequestId() {
  static thread_local std::mt19937_64 gen([] {
    std::random_device rd;
    return (static_cast<uint64_t>(rd()) << 32) ^ rd() ^
           static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  }());
  char buf[33];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(gen()),
                static_cast<unsigned long long>(gen()));
  return buf;
}

Client::Client(ClientOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_ENABLE_RETRIES, 0);  // retries are ours
  args.SetMaxReceiveMessageSize(64 << 20);
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (impl_->options.tls) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = impl_->options.tls_ca_pem;
    ssl.pem_cert_chain = impl_->options.tls_cert_pem;
    ssl.pem_private_key = impl_->options.tls_key_pem;
    credentials = grpc::SslCredentials(ssl);
    if (!impl_->options.tls_server_name.empty()) {
      args.SetSslTargetNameOverride(impl_->options.tls_server_name);
    }
  }
  impl_->channel = grpc::CreateCustomChannel(impl_->options.address, credentials, args);
  impl_->health = grpc::health::v1::Health::NewStub(impl_->channel);
  impl_->affordances = v1::AffordanceService::NewStub(impl_->channel);
  impl_->knowledge = v1::KnowledgeService::NewStub(impl_->channel);
  impl_->sites = v1::SiteService::NewStub(impl_->channel);
  impl_->learner = v1::LearnerService::NewStub(impl_->channel);
  impl_->tokens = v1::TokenService::NewStub(impl_->channel);
}

Client::~Client() = default;
Client::Client(Client&&) noexcept = default;
Client& Client::operator=(Client&&) noexcept = default;

const ClientOptions& Client::options() const { return impl_->options; }

absl::StatusOr<ServingStatus> Client::Health(const std::string& service) {
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  auto response = impl_->Unary<grpc::health::v1::HealthCheckResponse>(
      "Health.Check", impl_->health, request, &grpc::health::v1::Health::Stub::Check);
  if (!response.ok()) return response.status();
  switch (response->status()) {
    case grpc::health::v1::HealthCheckResponse::SERVING:
      return ServingStatus::kServing;
    case grpc::health::v1::HealthCheckResponse::NOT_SERVING:
      return ServingStatus::kNotServing;
    case grpc::health::v1::HealthCheckResponse::SERVICE_UNKNOWN:
      return ServingStatus::kServiceUnknown;
    default:
      return ServingStatus::kUnknown;
  }
}

absl::StatusOr<v1::GetAffordancesResponse> Client::GetAffordances(
    const v1::GetAffordancesRequest& request) {
  return impl_->Unary<v1::GetAffordancesResponse>("GetAffordances", impl_->affordances, request,
                                                  &v1::AffordanceService::Stub::GetAffordances);
}

absl::StatusOr<v1::GetAffordancesResponse> Client::GetAffordances(const std::string& object,
                                                                  bool known_only) {
  v1::GetAffordancesRequest request;
  request.set_object(object);
  request.set_include_inferred(!known_only);
  return GetAffordances(request);
}

absl::StatusOr<v1::FindObjectsResponse> Client::FindObjects(const v1::FindObjectsRequest& request) {
  return impl_->Unary<v1::FindObjectsResponse>("FindObjects", impl_->affordances, request,
                                               &v1::AffordanceService::Stub::FindObjects);
}

absl::StatusOr<v1::FindSubstitutesResponse> Client::FindSubstitutes(
    const v1::FindSubstitutesRequest& request) {
  return impl_->Unary<v1::FindSubstitutesResponse>("FindSubstitutes", impl_->affordances, request,
                                                   &v1::AffordanceService::Stub::FindSubstitutes);
}

absl::StatusOr<v1::ScoreRelationsResponse> Client::ScoreRelations(
    const v1::ScoreRelationsRequest& request) {
  return impl_->Unary<v1::ScoreRelationsResponse>("ScoreRelations", impl_->affordances, request,
                                                  &v1::AffordanceService::Stub::ScoreRelations);
}

std::unique_ptr<ChangeStream> Client::Watch(const v1::WatchAffordancesRequest& request) {
  return std::make_unique<GrpcChangeStream>(impl_->affordances.get(), request,
                                            impl_->options.address, impl_->options.token);
}

absl::StatusOr<v1::ObserveResponse> Client::Observe(v1::ObserveRequest request) {
  if (request.request_id().empty()) request.set_request_id(NewRequestId());
  return impl_->Unary<v1::ObserveResponse>("Observe", impl_->knowledge, request,
                                           &v1::KnowledgeService::Stub::Observe);
}

absl::StatusOr<v1::SetFeaturesResponse> Client::SetFeatures(const v1::SetFeaturesRequest& request) {
  return impl_->Unary<v1::SetFeaturesResponse>("SetFeatures", impl_->knowledge, request,
                                               &v1::KnowledgeService::Stub::SetFeatures);
}

absl::StatusOr<v1::GetFeaturesResponse> Client::GetFeatures(const v1::GetFeaturesRequest& request) {
  return impl_->Unary<v1::GetFeaturesResponse>("GetFeatures", impl_->knowledge, request,
                                               &v1::KnowledgeService::Stub::GetFeatures);
}

absl::StatusOr<v1::DefinePredicateResponse> Client::DefinePredicate(
    const v1::DefinePredicateRequest& request) {
  return impl_->Unary<v1::DefinePredicateResponse>("DefinePredicate", impl_->knowledge, request,
                                                   &v1::KnowledgeService::Stub::DefinePredicate);
}

absl::StatusOr<v1::ListPredicatesResponse> Client::ListPredicates(
    const v1::ListPredicatesRequest& request) {
  return impl_->Unary<v1::ListPredicatesResponse>("ListPredicates", impl_->knowledge, request,
                                                  &v1::KnowledgeService::Stub::ListPredicates);
}

absl::StatusOr<std::vector<v1::Predicate>> Client::AllPredicates() {
  std::vector<v1::Predicate> all;
  v1::ListPredicatesRequest request;
  do {
    auto page = ListPredicates(request);
    if (!page.ok()) return page.status();
    all.insert(all.end(), page->predicates().begin(), page->predicates().end());
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  return all;
}

absl::StatusOr<v1::ListEntitiesResponse> Client::ListEntities(
    const v1::ListEntitiesRequest& request) {
  return impl_->Unary<v1::ListEntitiesResponse>("ListEntities", impl_->knowledge, request,
                                                &v1::KnowledgeService::Stub::ListEntities);
}

absl::StatusOr<v1::Site> Client::AddSite(const v1::AddSiteRequest& request) {
  return impl_->Unary<v1::Site>("AddSite", impl_->sites, request, &v1::SiteService::Stub::AddSite,
                                impl_->options.admin_deadline);
}

absl::StatusOr<v1::RemoveSiteResponse> Client::RemoveSite(const v1::RemoveSiteRequest& request) {
  return impl_->Unary<v1::RemoveSiteResponse>("RemoveSite", impl_->sites, request,
                                              &v1::SiteService::Stub::RemoveSite,
                                              impl_->options.admin_deadline);
}

absl::StatusOr<v1::Site> Client::ResumeSite(const v1::ResumeSiteRequest& request) {
  return impl_->Unary<v1::Site>("ResumeSite", impl_->sites, request,
                                &v1::SiteService::Stub::ResumeSite, impl_->options.admin_deadline);
}

absl::StatusOr<v1::ListSitesResponse> Client::ListSites() {
  return impl_->Unary<v1::ListSitesResponse>("ListSites", impl_->sites, v1::ListSitesRequest{},
                                             &v1::SiteService::Stub::ListSites);
}

absl::StatusOr<v1::StartTrainingResponse> Client::StartTraining(
    v1::StartTrainingRequest request) {
  if (request.request_id().empty()) request.set_request_id(NewRequestId());
  return impl_->Unary<v1::StartTrainingResponse>("StartTraining", impl_->learner, request,
                                                 &v1::LearnerService::Stub::StartTraining);
}

absl::StatusOr<v1::Job> Client::GetJob(const std::string& job_id) {
  v1::GetJobRequest request;
  request.set_job_id(job_id);
  return impl_->Unary<v1::Job>("GetJob", impl_->learner, request,
                               &v1::LearnerService::Stub::GetJob);
}

absl::StatusOr<v1::ListJobsResponse> Client::ListJobs(uint32_t limit) {
  v1::ListJobsRequest request;
  request.set_limit(limit);
  return impl_->Unary<v1::ListJobsResponse>("ListJobs", impl_->learner, request,
                                            &v1::LearnerService::Stub::ListJobs);
}

absl::StatusOr<v1::Job> Client::CancelJob(const std::string& job_id) {
  v1::CancelJobRequest request;
  request.set_job_id(job_id);
  return impl_->Unary<v1::Job>("CancelJob", impl_->learner, request,
                               &v1::LearnerService::Stub::CancelJob);
}

absl::StatusOr<v1::ListModelsResponse> Client::ListModels(uint32_t limit) {
  v1::ListModelsRequest request;
  request.set_limit(limit);
  return impl_->Unary<v1::ListModelsResponse>("ListModels", impl_->learner, request,
                                              &v1::LearnerService::Stub::ListModels);
}

absl::StatusOr<v1::Model> Client::ActivateModel(int64_t version) {
  v1::ActivateModelRequest request;
  request.set_version(version);
  return impl_->Unary<v1::Model>("ActivateModel", impl_->learner, request,
                                 &v1::LearnerService::Stub::ActivateModel);
}

absl::StatusOr<v1::Model> Client::RollbackModel() {
  return impl_->Unary<v1::Model>("RollbackModel", impl_->learner, v1::RollbackModelRequest{},
                                 &v1::LearnerService::Stub::RollbackModel);
}

absl::StatusOr<v1::CreateTokenResponse> Client::CreateToken(const v1::CreateTokenRequest& request) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + impl_->options.deadline);
  if (!impl_->options.token.empty()) {
    context.AddMetadata("authorization", "Bearer " + impl_->options.token);
  }
  v1::CreateTokenResponse response;
  absl::Status s = internal::FromGrpc(impl_->tokens->CreateToken(&context, request, &response),
                                      "CreateToken", impl_->options.address);
  if (!s.ok()) return s;
  return response;
}

absl::StatusOr<v1::RevokeTokenResponse> Client::RevokeToken(const v1::RevokeTokenRequest& request) {
  return impl_->Unary<v1::RevokeTokenResponse>("RevokeToken", impl_->tokens, request,
                                               &v1::TokenService::Stub::RevokeToken);
}

absl::StatusOr<v1::ListTokensResponse> Client::ListTokens() {
  return impl_->Unary<v1::ListTokensResponse>("ListTokens", impl_->tokens, v1::ListTokensRequest{},
                                              &v1::TokenService::Stub::ListTokens);
}

}  // namespace roar
