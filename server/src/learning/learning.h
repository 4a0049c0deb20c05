// Background learning: training jobs on a dedicated low-priority thread of
// their own Boost.Asio executor (never a gRPC or database-pool thread), whose
// learning runs in a worker process (training_worker.h), the retraining
// schedule fed by the change notifications, validation and promotion of new
// models, time limits, and model administration.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "db/learning_store.h"
#include "roar/server/options.h"
#include "roar/v1/learner.pb.h"

namespace roar::server {

// Gives a thread or process (Linux: both are tasks; serving threads keep
// theirs) the niceness `nice` and, with `cpus` (not empty), restricts it to
// those processors. The policy stays the normal one: under SCHED_IDLE the
// scheduler counts a processor running only the training as free and sends
// waking serving threads there, where they wait while the training is inside
// a system call (the kernel is not preemptible); at niceness 19 the processor
// counts as busy and they go to an idle one (bench/RESULTS.md, Background
// learning: p99 ratio 0.78-0.79 against 1.00-1.03 under SCHED_IDLE).
absl::Status LowerPriority(pid_t task, int nice, const std::vector<int>& cpus = {});

// The promotion gate (README "Promotion"): a candidate with these held-out
// metrics is promoted only if it beats the per-column base rate in both
// log-loss and AUC and its skill over that base rate is below the active
// model's (as stored) in neither; the reason says which comparison decided.
Promotion DecidePromotion(const std::map<std::string, double>& candidate,
                          const ActiveModel& active);

// Thread-safe. Every model it stores is a row of roar.models with its
// predictions; a job that fails or is cancelled changes no model.
class Learning {
 public:
  using Deadline = std::chrono::system_clock::time_point;

  // `instance` is the server's instance id (it tags the jobs).
  Learning(std::string conninfo, LearningOptions options, std::string instance);
  ~Learning();  // Stop()s

  // Marks jobs of servers that are gone as interrupted, counts the evidence
  // the newest model has not seen and starts the training thread.
  absl::Status Start();
  // Cancels the running job and the queued ones, and joins the thread.
  // Idempotent.
  void Stop();

  // This server's training jobs: queued here (not begun) and running.
  struct JobCounts {
    int queued = 0;
    int running = 0;
  };
  JobCounts Jobs() const;

  // New evidence was committed: `count` (transaction, cell) notifications (or
  // (transaction, object) for a statement of more than 10,000 rows).
  // Called by the change feed; never blocks.
  void OnEvidence(size_t count);

  // LearnerService (proto/roar/v1/learner.proto). Each call blocks on the
  // database: run them off the gRPC threads.
  absl::StatusOr<v1::StartTrainingResponse> StartTraining(const v1::StartTrainingRequest& request,
                                                          Deadline deadline);
  absl::StatusOr<v1::Job> GetJob(const v1::GetJobRequest& request, Deadline deadline);
  absl::StatusOr<v1::ListJobsResponse> ListJobs(const v1::ListJobsRequest& request,
                                                Deadline deadline);
  // Waits (until the deadline) for a running job to stop, then returns it.
  absl::StatusOr<v1::Job> CancelJob(const v1::CancelJobRequest& request, Deadline deadline);
  absl::StatusOr<v1::ListModelsResponse> ListModels(const v1::ListModelsRequest& request,
                                                    Deadline deadline);
  absl::StatusOr<v1::Model> ActivateModel(const v1::ActivateModelRequest& request,
                                          Deadline deadline);
  absl::StatusOr<v1::Model> RollbackModel(const v1::RollbackModelRequest& request,
                                          Deadline deadline);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace roar::server
