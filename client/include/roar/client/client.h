// roar::Client: a typed C++ client of the ROAR server with deadlines and
// retries; errors come back as absl::Status.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/v1/affordance.pb.h"
#include "roar/v1/knowledge.pb.h"
#include "roar/v1/learner.pb.h"
#include "roar/v1/sites.pb.h"
#include "roar/v1/tokens.pb.h"

namespace roar {

// How a Client talks to the server.
struct ClientOptions {
  // Server address, host:port.
  std::string address = "127.0.0.1:50051";
  // Deadline of each call (each attempt).
  std::chrono::milliseconds deadline{5000};
  // Deadline of the site administration calls (AddSite, RemoveSite,
  // ResumeSite), which wait for peers (a slot waits for the peer's open
  // transactions); the longer of this and `deadline` applies.
  std::chrono::milliseconds admin_deadline{60000};
  // Attempts for calls that fail UNAVAILABLE (1: no retry). Every call of
  // this client is idempotent (Observe through its request id).
  int max_attempts = 4;
  // First back-off between attempts; doubled after each one.
  std::chrono::milliseconds initial_backoff{50};
  // Bearer token sent with every call ("authorization: Bearer TOKEN");
  // empty: none.
  std::string token{};
  // TLS instead of plaintext. The server's certificate is checked against
  // tls_ca_pem (PEM; empty: the system's roots).
  bool tls = false;
  std::string tls_ca_pem{};
  // Mutual TLS: this client's PEM certificate chain and private key.
  std::string tls_cert_pem{};
  std::string tls_key_pem{};
  // The name the server's certificate must carry (empty: the address's host).
  std::string tls_server_name{};
};

// Serving status reported by the server's grpc.health.v1 service.
enum class ServingStatus { kUnknown, kServing, kNotServing, kServiceUnknown };

// Name of a ServingStatus as the health protocol spells it ("SERVING", ...).
const char* ServingStatusName(ServingStatus status);

// A new random request id for Observe (32 hex digits).
std::string NewRequestId();

// A WatchAffordances stream; read it with Next until it returns false.
class ChangeStream {
 public:
  virtual ~ChangeStream() = default;
  // Blocks for the next change; false when the stream ended (see Finish).
  virtual bool Next(v1::AffordanceChange* change) = 0;
  // Ends the stream from any thread; Next then returns false.
  virtual void Cancel() = 0;
  // How the stream ended (after Next returned false).
  virtual absl::Status Finish() = 0;
};

// A connection to one ROAR server. Thread-safe; calls may run concurrently.
class Client {
 public:
  explicit Client(ClientOptions options);
  ~Client();
  Client(Client&&) noexcept;
  Client& operator=(Client&&) noexcept;

  // Health of the whole server (service "") or of one service.
  absl::StatusOr<ServingStatus> Health(const std::string& service = "");

  // AffordanceService (see proto/roar/v1/affordance.proto).
  absl::StatusOr<v1::GetAffordancesResponse> GetAffordances(const v1::GetAffordancesRequest& request);
  // Every affordance of `object` (inferred ones too unless known_only).
  absl::StatusOr<v1::GetAffordancesResponse> GetAffordances(const std::string& object,
                                                            bool known_only = false);
  absl::StatusOr<v1::FindObjectsResponse> FindObjects(const v1::FindObjectsRequest& request);
  absl::StatusOr<v1::FindSubstitutesResponse> FindSubstitutes(
      const v1::FindSubstitutesRequest& request);
  absl::StatusOr<v1::ScoreRelationsResponse> ScoreRelations(const v1::ScoreRelationsRequest& request);
  // Opens a change stream (no deadline; cancel it to end it).
  std::unique_ptr<ChangeStream> Watch(const v1::WatchAffordancesRequest& request);

  // KnowledgeService (see proto/roar/v1/knowledge.proto). An Observe request
  // without a request id gets a new one, so that its retries are stored once.
  absl::StatusOr<v1::ObserveResponse> Observe(v1::ObserveRequest request);
  absl::StatusOr<v1::SetFeaturesResponse> SetFeatures(const v1::SetFeaturesRequest& request);
  absl::StatusOr<v1::GetFeaturesResponse> GetFeatures(const v1::GetFeaturesRequest& request);
  absl::StatusOr<v1::DefinePredicateResponse> DefinePredicate(
      const v1::DefinePredicateRequest& request);
  absl::StatusOr<v1::ListPredicatesResponse> ListPredicates(const v1::ListPredicatesRequest& request);
  // Every predicate, following the pages.
  absl::StatusOr<std::vector<v1::Predicate>> AllPredicates();
  absl::StatusOr<v1::ListEntitiesResponse> ListEntities(const v1::ListEntitiesRequest& request);

  // SiteService (see proto/roar/v1/sites.proto): this site's peers.
  absl::StatusOr<v1::Site> AddSite(const v1::AddSiteRequest& request);
  absl::StatusOr<v1::RemoveSiteResponse> RemoveSite(const v1::RemoveSiteRequest& request);
  absl::StatusOr<v1::ListSitesResponse> ListSites();
  absl::StatusOr<v1::Site> ResumeSite(const v1::ResumeSiteRequest& request);

  // LearnerService (see proto/roar/v1/learner.proto): training jobs and
  // models. A StartTraining request without a request id gets a new one, so
  // that its retries start one job.
  absl::StatusOr<v1::StartTrainingResponse> StartTraining(v1::StartTrainingRequest request);
  absl::StatusOr<v1::Job> GetJob(const std::string& job_id);
  absl::StatusOr<v1::ListJobsResponse> ListJobs(uint32_t limit = 0);
  absl::StatusOr<v1::Job> CancelJob(const std::string& job_id);
  absl::StatusOr<v1::ListModelsResponse> ListModels(uint32_t limit = 0);
  absl::StatusOr<v1::Model> ActivateModel(int64_t version);
  absl::StatusOr<v1::Model> RollbackModel();
  // TokenService (see proto/roar/v1/tokens.proto; needs an admin token).
  // CreateToken is not retried: a lost reply would leave a token whose secret
  // nobody has.
  absl::StatusOr<v1::CreateTokenResponse> CreateToken(const v1::CreateTokenRequest& request);
  absl::StatusOr<v1::RevokeTokenResponse> RevokeToken(const v1::RevokeTokenRequest& request);
  absl::StatusOr<v1::ListTokensResponse> ListTokens();

  const ClientOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace roar
