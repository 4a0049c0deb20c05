// What background learning asks PostgreSQL (libpqxx behind an API without
// libpqxx types): training jobs, the training data, models with their
// predictions (COPY), promotion, activation, rollback and retention.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stop_token>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "read/read_model.h"
#include "roar/v1/learner.pb.h"

namespace roar::server {

// Everything one training job learns from, read in one repeatable-read
// transaction, with the evidence it covers.
struct TrainingData {
  std::vector<TrainingFact> facts;
  std::vector<TrainingFeature> features;
  // Observations in the database at that moment, and the newest id per site.
  int64_t observations = 0;
  std::map<std::string, int64_t> newest_ids;
};

// What a job asks for.
struct JobSpec {
  std::string learner;
  std::map<std::string, std::string> parameters;
  // "request", "evidence" or "schedule".
  std::string trigger = "request";
  // Client request id (empty: none).
  std::string request_id;
};

// A trained model as it is stored (its row but for version and status).
struct ModelRecord {
  std::string learner;
  std::map<std::string, std::string> parameters;
  uint64_t training_size = 0;
  std::string data_snapshot;  // JSON text
  std::map<std::string, double> metrics;
  // The reliability diagram of the held-out cells, as JSON (the training
  // worker's TrainingResult::reliability_json).
  std::string reliability_json;
};

// The active model's version (0: none) and its held-out metrics.
struct ActiveModel {
  int64_t version = 0;
  std::map<std::string, double> metrics;
};

// Whether a new model replaces the active one, and why (or why not).
struct Promotion {
  bool promote = false;
  std::string reason;
};

// Decides the promotion against the active model as it is in the
// transaction that stores the new one.
using PromotionRule = std::function<Promotion(const ActiveModel&)>;

// The outcome of storing a model.
struct StoredModel {
  int64_t version = 0;
  Promotion promotion;
  // Older models whose predictions were pruned.
  int64_t pruned = 0;
};

// The application_name of a server's learning connections: a job whose
// server has none connected was interrupted.
std::string LearningApplicationName(const std::string& instance);

// Thread-safe; the training thread's calls use a connection of their own, so
// that administration never waits for a long training transaction.
class LearningStore {
 public:
  using Deadline = std::chrono::system_clock::time_point;

  // Gives the process of a database backend the training thread's priority.
  using LowerBackend = std::function<absl::Status(int pid)>;

  // `instance` is this server's instance id (it tags its jobs). The database
  // backend of the training connection is given to `lower_backend` (none:
  // it keeps its priority) when it runs on this machine; an error (a user
  // this process may not change) leaves it its own (logged).
  LearningStore(std::string conninfo, std::string instance, LowerBackend lower_backend = nullptr);
  ~LearningStore();

  // Opens the training connection (this server's jobs are then live) and
  // marks queued or running jobs of servers that are gone as failed
  // ('interrupted'). Returns how many were marked.
  absl::StatusOr<int64_t> Open();
  // Observations stored after the data snapshot of the newest model (all of
  // them when there is none).
  absl::StatusOr<int64_t> ObservationsSinceNewestModel();

  // Jobs (administration connection).
  // A new queued job (second: true), or the job of the same request id
  // (second: false).
  absl::StatusOr<std::pair<v1::Job, bool>> CreateJob(const JobSpec& spec, Deadline deadline);
  absl::StatusOr<v1::Job> GetJob(int64_t id, Deadline deadline);
  absl::StatusOr<v1::ListJobsResponse> ListJobs(uint32_t limit, Deadline deadline);
  // Cancels a job that is still queued; false if it is not (any more).
  absl::StatusOr<bool> CancelQueuedJob(int64_t id, const std::string& reason, Deadline deadline);
  // Cancels every queued job of this server (it is stopping).
  absl::Status CancelQueuedJobsOfThisServer(const std::string& reason);

  // Training (the training thread's connection).
  // Queued -> running; false if the job is not queued (it was cancelled).
  absl::StatusOr<bool> BeginJob(int64_t id);
  absl::Status UpdateJob(int64_t id, double progress, const std::vector<std::string>& log);
  // Running -> failed or cancelled ("failed", "cancelled"), with the error.
  absl::Status EndJob(int64_t id, const std::string& state, const std::string& error,
                      const std::vector<std::string>& log);
  absl::StatusOr<TrainingData> LoadTrainingData();
  // In one transaction: the model row, its predictions (COPY), its promotion
  // decided by `rule` (activating it), the retention (the predictions of
  // every model but the `keep` newest and the active one are deleted), and
  // the job's success with `log` and the line `outcome` makes of the result.
  // Nothing is committed if `stop` is requested before the commit
  // (CANCELLED).
  absl::StatusOr<StoredModel> StoreModel(
      int64_t job_id, const ModelRecord& model, const std::vector<CellPrediction>& predictions,
      const PromotionRule& rule, size_t keep, std::stop_token stop, std::vector<std::string> log,
      const std::function<std::string(const StoredModel&)>& outcome);

  // Models (administration connection).
  absl::StatusOr<v1::ListModelsResponse> ListModels(uint32_t limit, Deadline deadline);
  absl::StatusOr<v1::Model> Activate(int64_t version, Deadline deadline);
  absl::StatusOr<v1::Model> Rollback(Deadline deadline);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace roar::server
