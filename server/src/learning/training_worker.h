// The training worker: the learning of a job (tensor, validation, fit,
// prediction) runs in a process of its own (roar-train-worker), so that a
// crash or a runaway fit cannot take the server down, its CPU time is charged
// to a session of its own (not to the server's) and its memory traffic (page
// faults, mmap, allocator) stays out of the server's address space. The
// server sends the training data over a socket and reads back phases,
// progress and the predictions.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <stop_token>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "read/read_model.h"
#include "roar/server/options.h"

namespace roar::server {

// The held-out figures every model stores (metrics by these names): on the
// validation fit's held-out cells (withheld known cells and a weighted sample
// of unobserved ones), its AUC and calibration, and the same of the
// per-column base rate; how many held-out cells of each kind there were.
inline constexpr const char* kHeldOutAuc = "held_out_auc";
inline constexpr const char* kLogLoss = "log_loss";
inline constexpr const char* kBrier = "brier";
inline constexpr const char* kEce = "ece";
inline constexpr const char* kBaseAuc = "base_auc";
inline constexpr const char* kBaseLogLoss = "base_log_loss";
inline constexpr const char* kBaseBrier = "base_brier";
inline constexpr const char* kBaseEce = "base_ece";
inline constexpr const char* kHeldOutPositives = "held_out_positives";
inline constexpr const char* kHeldOutKnownNegatives = "held_out_known_negatives";
inline constexpr const char* kHeldOutUnobserved = "held_out_unobserved";

// The promotion gate's minimum evidence: a model is judged only on at least
// this many held-out cells that hold and as many that do not.
inline constexpr size_t kGateMinPositives = 20;
inline constexpr size_t kGateMinNegatives = 20;

// The share of the known cells withheld to validate a fit: `configured`
// (0.1 by default), raised up to 0.3 when fewer would leave fewer than
// kGateMinPositives + 5 holding cells to judge it on.
double ValidationFraction(double configured, size_t holding_cells);

// What a worker learns from and how.
struct TrainingRequest {
  std::string learner;
  std::map<std::string, std::string> parameters;
  double validation_fraction = 0.1;
  double prediction_floor = 0.2;
  double prediction_min_score = 0.01;
  uint64_t predictions_per_object = 50;
  TrainingFault fault = TrainingFault::kNone;
  // The niceness of the worker's session (its scheduling group, autogroup):
  // 19 makes the whole worker yield to every other session.
  int session_nice = 19;
  // Add WordNet's lexical features to the objects (from `lexicon_dir`, empty:
  // learners::Lexicon::DefaultDir()); unless the parameters fix
  // lexicon_weight, validation chooses it (0: the lexicon is not used).
  bool lexicon = false;
  std::string lexicon_dir;
  std::vector<TrainingFact> facts;
  std::vector<TrainingFeature> features;
};

// What a worker learnt.
struct TrainingResult {
  std::map<std::string, double> metrics;
  // The fitted model's parameters (defaults filled in).
  std::map<std::string, std::string> parameters;
  uint64_t cells = 0;
  uint64_t objects = 0;
  std::vector<CellPrediction> predictions;
  // The reliability diagram of the held-out cells, as JSON: {"model": [bins],
  // "base_rate": [bins]}, each bin {lower, upper, mean_predicted,
  // observed_rate, weight, count}.
  std::string reliability_json;
};

// What the worker reports while it runs: a phase (a line of the job's log)
// with the job progress it begins at, and progress within a phase.
struct WorkerEvents {
  std::function<void(const std::string& phase, double progress)> phase;
  std::function<void(double progress)> progress;
};

// The worker executable: `configured` if set, else roar-train-worker in the
// directory of the running program, else the one of the build tree;
// NOT_FOUND names where it was looked for.
absl::StatusOr<std::filesystem::path> TrainingWorkerPath(const std::filesystem::path& configured);

// Runs `request` in a new worker process (its own session, the calling
// thread's scheduling policy and niceness) and waits for its result. The
// worker is killed when `stop` is requested (CANCELLED) or at `deadline`
// (DEADLINE_EXCEEDED naming `limit`, e.g. "--training-time-limit 3600 s");
// a worker that dies is an INTERNAL error naming the signal or exit status;
// an error the learner returned keeps its code and message.
absl::StatusOr<TrainingResult> TrainInWorker(const TrainingRequest& request,
                                             const std::filesystem::path& worker,
                                             std::chrono::steady_clock::time_point deadline,
                                             const std::string& limit, std::stop_token stop,
                                             const WorkerEvents& events);

// The worker's side: reads one request from `in`, trains, writes the events
// and the result (or the error) to `out`. Returns the process exit code.
int TrainingWorkerMain(int in, int out);

}  // namespace roar::server
