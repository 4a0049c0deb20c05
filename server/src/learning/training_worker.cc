// The training worker process and the server's side of it: spawning, the
// messages on the socket between them, limits and the worker's fate.
#include "learning/training_worker.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "roar/common/status.h"
#include "roar/learners/evaluation.h"
#include "roar/learners/learner.h"
#include "roar/learners/lexicon.h"
#include "roar/worker/training_worker.pb.h"

extern char** environ;

namespace roar::server {
namespace {

using SteadyClock = std::chrono::steady_clock;

// ------------------------------------------------------------ wire format
// Messages of proto/roar/worker/training_worker.proto, each framed as a u64
// length in host byte order (both ends are this machine) and the serialised
// message.

// The largest message a frame may hold (protobuf's own limit).
constexpr uint64_t kMaxMessageBytes = std::numeric_limits<int32_t>::max();
constexpr size_t kHeaderBytes = sizeof(uint64_t);

std::string Frame(const google::protobuf::MessageLite& message) {
  const uint64_t n = message.ByteSizeLong();
  std::string out(reinterpret_cast<const char*>(&n), sizeof n);
  message.AppendToString(&out);
  return out;
}

// What TakeMessage found at the front of a buffer.
enum class Taken { kNone, kMessage, kMalformed };

// Takes one complete message off the front of `buffer`, if there is one; a
// length no message can have is malformed at once (nothing waits for it).
Taken TakeMessage(std::string* buffer, google::protobuf::MessageLite* message) {
  if (buffer->size() < kHeaderBytes) return Taken::kNone;
  uint64_t n = 0;
  std::memcpy(&n, buffer->data(), sizeof n);
  if (n > kMaxMessageBytes) return Taken::kMalformed;
  if (buffer->size() - kHeaderBytes < n) return Taken::kNone;
  const bool parsed = message->ParseFromArray(buffer->data() + kHeaderBytes, static_cast<int>(n));
  buffer->erase(0, kHeaderBytes + n);
  return parsed ? Taken::kMessage : Taken::kMalformed;
}

worker::Fault FaultToProto(TrainingFault fault) {
  switch (fault) {
    case TrainingFault::kCrash:
      return worker::FAULT_CRASH;
    case TrainingFault::kHang:
      return worker::FAULT_HANG;
    case TrainingFault::kNone:
      break;
  }
  return worker::FAULT_NONE;
}

std::string EncodeRequest(const TrainingRequest& r) {
  worker::Request m;
  m.set_learner(r.learner);
  m.mutable_parameters()->insert(r.parameters.begin(), r.parameters.end());
  m.set_validation_fraction(r.validation_fraction);
  m.set_prediction_floor(r.prediction_floor);
  m.set_prediction_min_score(r.prediction_min_score);
  m.set_predictions_per_object(r.predictions_per_object);
  m.set_fault(FaultToProto(r.fault));
  m.set_session_nice(r.session_nice);
  m.set_lexicon(r.lexicon);
  m.set_lexicon_dir(r.lexicon_dir);
  m.mutable_facts()->Reserve(static_cast<int>(r.facts.size()));
  for (const auto& f : r.facts) {
    worker::Fact* out = m.add_facts();
    out->set_object(f.object);
    out->set_action(f.action);
    out->set_role(f.role);
    out->set_score(f.score);
    out->set_weight(f.weight);
  }
  m.mutable_features()->Reserve(static_cast<int>(r.features.size()));
  for (const auto& f : r.features) {
    worker::Feature* out = m.add_features();
    out->set_object(f.object);
    out->set_feature(f.feature);
    out->set_value(f.value);
  }
  return Frame(m);
}

// False for a value no sender of this build writes (a fault it does not know).
bool DecodeRequest(worker::Request& m, TrainingRequest* r) {
  switch (m.fault()) {
    case worker::FAULT_NONE:
      r->fault = TrainingFault::kNone;
      break;
    case worker::FAULT_CRASH:
      r->fault = TrainingFault::kCrash;
      break;
    case worker::FAULT_HANG:
      r->fault = TrainingFault::kHang;
      break;
    default:
      return false;
  }
  r->learner = std::move(*m.mutable_learner());
  for (auto& [k, v] : *m.mutable_parameters()) r->parameters[k] = std::move(v);
  r->validation_fraction = m.validation_fraction();
  r->prediction_floor = m.prediction_floor();
  r->prediction_min_score = m.prediction_min_score();
  r->predictions_per_object = m.predictions_per_object();
  r->session_nice = m.session_nice();
  r->lexicon = m.lexicon();
  r->lexicon_dir = std::move(*m.mutable_lexicon_dir());
  r->facts.reserve(static_cast<size_t>(m.facts_size()));
  for (auto& f : *m.mutable_facts()) {
    r->facts.push_back(TrainingFact{std::move(*f.mutable_object()), std::move(*f.mutable_action()),
                                    std::move(*f.mutable_role()), f.score(), f.weight()});
  }
  r->features.reserve(static_cast<size_t>(m.features_size()));
  for (auto& f : *m.mutable_features()) {
    r->features.push_back(
        TrainingFeature{std::move(*f.mutable_object()), std::move(*f.mutable_feature()), f.value()});
  }
  return true;
}

std::string EncodeResult(const TrainingResult& r) {
  worker::Event e;
  worker::Result* m = e.mutable_result();
  m->mutable_metrics()->insert(r.metrics.begin(), r.metrics.end());
  m->mutable_parameters()->insert(r.parameters.begin(), r.parameters.end());
  m->set_cells(r.cells);
  m->set_objects(r.objects);
  m->mutable_predictions()->Reserve(static_cast<int>(r.predictions.size()));
  for (const auto& p : r.predictions) {
    worker::Prediction* out = m->add_predictions();
    out->set_object(p.object);
    out->set_action(p.action);
    out->set_role(p.role);
    out->set_score(p.score);
    out->set_confidence(p.confidence);
  }
  m->set_reliability_json(r.reliability_json);
  return Frame(e);
}

TrainingResult DecodeResult(worker::Result& m) {
  TrainingResult r;
  r.metrics.insert(m.metrics().begin(), m.metrics().end());
  for (auto& [k, v] : *m.mutable_parameters()) r.parameters[k] = std::move(v);
  r.cells = m.cells();
  r.objects = m.objects();
  r.predictions.reserve(static_cast<size_t>(m.predictions_size()));
  for (auto& p : *m.mutable_predictions()) {
    r.predictions.push_back(CellPrediction{std::move(*p.mutable_object()),
                                           std::move(*p.mutable_action()),
                                           std::move(*p.mutable_role()), p.score(), p.confidence()});
  }
  r.reliability_json = std::move(*m.mutable_reliability_json());
  return r;
}

// The status an Error event stands for; a code no status has is UNKNOWN.
absl::Status StatusOf(const worker::Event::Error& e) {
  const int code = e.code();
  // absl's canonical codes are 0 (OK) to 16 (UNAUTHENTICATED).
  const bool known = code > 0 && code <= static_cast<int>(absl::StatusCode::kUnauthenticated);
  return absl::Status(known ? static_cast<absl::StatusCode>(code) : absl::StatusCode::kUnknown,
                      e.message());
}

// ------------------------------------------------------------ the worker

// Writes all of `bytes`; false if the server is gone.
bool WriteAll(int fd, const std::string& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

// The tensor of the facts and features (known cells with their belief as
// score and their total evidence weight as weight).
absl::StatusOr<learners::RelationTensor> TensorOf(const TrainingRequest& r) {
  learners::RelationTensor t(learners::TensorKind::kAffordance);
  for (const auto& f : r.facts) {
    ROAR_RETURN_IF_ERROR(t.Add(f.object, f.action, f.role, f.score, f.weight));
  }
  for (const auto& f : r.features) ROAR_RETURN_IF_ERROR(t.SetFeature(f.object, f.feature, f.value));
  return t;
}

// The predictions worth storing: for every object, the cells of the
// (action, role) columns that hold a known cell somewhere, unknown for the
// object, whose calibrated probability is at least `min_score` with
// confidence >= `floor`; at most `per_object` of them, most probable first.
// Cells below 0.5 are candidates: served only to reads that ask for them
// (README "Candidates").
std::vector<CellPrediction> PredictMissing(const learners::Model& model,
                                           const learners::RelationTensor& t, double min_score,
                                           double floor, size_t per_object) {
  std::set<std::pair<int32_t, int32_t>> column_set;
  for (const auto& c : t.cells()) column_set.emplace(c.key.action, c.key.role);
  const std::vector<std::pair<int32_t, int32_t>> columns(column_set.begin(), column_set.end());
  std::vector<CellPrediction> out;
  std::vector<learners::CellKey> keys;
  std::vector<learners::Prediction> preds;
  std::vector<size_t> order;
  for (int32_t o = 0; o < t.objects().size(); ++o) {
    keys.clear();
    for (const auto& [a, r] : columns) {
      learners::CellKey k{o, a, r};
      if (t.Find(k) == nullptr) keys.push_back(k);
    }
    preds.resize(keys.size());
    model.Predict(keys, preds);
    order.clear();
    for (size_t i = 0; i < keys.size(); ++i) {
      if (preds[i].score >= min_score && preds[i].confidence >= floor) order.push_back(i);
    }
    const size_t n = std::min(order.size(), per_object);
    std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(n), order.end(),
                      [&](size_t a, size_t b) {
                        if (preds[a].score != preds[b].score)
                          return preds[a].score > preds[b].score;
                        return a < b;
                      });
    for (size_t i = 0; i < n; ++i) {
      const auto& k = keys[order[i]];
      out.push_back(CellPrediction{t.objects().Name(k.object), t.actions().Name(k.action),
                                   t.roles().Name(k.role), preds[order[i]].score,
                                   preds[order[i]].confidence});
    }
  }
  return out;
}

nlohmann::json BinsJson(const std::vector<learners::CalibrationBin>& bins) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& b : bins) {
    out.push_back({{"lower", b.lower},
                   {"upper", b.upper},
                   {"mean_predicted", b.mean_predicted},
                   {"observed_rate", b.observed_rate},
                   {"weight", b.weight},
                   {"count", b.count}});
  }
  return out;
}

std::string ReliabilityJson(const learners::ValidationReport& report) {
  return nlohmann::json{{"model", BinsJson(report.calibration.bins)},
                        {"base_rate", BinsJson(report.base_calibration.bins)}}
      .dump();
}

absl::StatusOr<TrainingResult> Train(const TrainingRequest& request, int out) {
  auto phase = [&](const std::string& text, double progress) {
    worker::Event e;
    e.mutable_phase()->set_text(text);
    e.mutable_phase()->set_progress(progress);
    WriteAll(out, Frame(e));
  };
  // Fit progress, at most 20 times a second.
  auto last = SteadyClock::now() - std::chrono::seconds(1);
  auto fit_options = [&](double from, double to) {
    learners::FitOptions o;
    o.threads = 1;
    o.params = learners::Params(request.parameters.begin(), request.parameters.end());
    o.progress = [&, from, to](double f, std::string_view) {
      if (SteadyClock::now() - last < std::chrono::milliseconds(50)) return;
      last = SteadyClock::now();
      worker::Event e;
      e.set_progress(from + (to - from) * std::clamp(f, 0.0, 1.0));
      WriteAll(out, Frame(e));
    };
    return o;
  };

  ROAR_ASSIGN_OR_RETURN(learners::RelationTensor tensor, TensorOf(request));
  if (tensor.cells().empty()) return absl::FailedPreconditionError("no facts to learn from");
  ROAR_ASSIGN_OR_RETURN(auto learner, learners::MakeLearner(request.learner));

  size_t holding = 0;
  for (const auto& c : tensor.cells()) holding += c.score >= 0.5;
  const size_t not_holding = tensor.cells().size() - holding;
  const double fraction = ValidationFraction(request.validation_fraction, holding);
  // The gate needs enough held-out cells that hold; see it before fitting.
  if (static_cast<double>(holding) * fraction < static_cast<double>(kGateMinPositives)) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "not enough evidence: %d known cells (%d holding, %d negatives); a model is judged on "
        "at least %d withheld cells that hold (%.0f%% of them are withheld: at least %d holding "
        "cells are needed); nothing was promoted",
        tensor.cells().size(), holding, not_holding, kGateMinPositives, 100 * fraction,
        static_cast<size_t>(std::ceil(static_cast<double>(kGateMinPositives) / fraction))));
  }
  // The lexicon's features; whether they help is chosen on validation, like
  // any parameter, unless the job's parameters fix lexicon_weight.
  std::vector<std::string> lexicon_weights = {""};  // "": the parameters as given
  // Beyond this many objects the lexical features (some 40 per object) would
  // cost more memory than the facts themselves: such jobs learn without them.
  constexpr int32_t kLexiconMaxObjects = 100000;
  if (request.lexicon && tensor.objects().size() > kLexiconMaxObjects) {
    phase(absl::StrFormat("lexicon: %d objects is more than %d; learning without it",
                          tensor.objects().size(), kLexiconMaxObjects),
          0.04);
  } else if (request.lexicon) {
    const std::string dir =
        request.lexicon_dir.empty() ? learners::Lexicon::DefaultDir() : request.lexicon_dir;
    auto lexicon = learners::Lexicon::Open(dir);
    if (!lexicon.ok()) {
      phase(absl::StrCat("lexicon: ", lexicon.status().message(), "; learning without it"), 0.04);
    } else {
      ROAR_ASSIGN_OR_RETURN(auto added, learners::AddLexicalFeatures(**lexicon, &tensor));
      phase(absl::StrFormat("lexicon: %d of %d objects found in WordNet",
                            added.entries.size() - added.unknown.size(), added.entries.size()),
            0.04);
      if (!request.parameters.contains("lexicon_weight")) lexicon_weights = {"0", "3"};
    }
  }
  phase(absl::StrFormat("validating %s on %d cells of %d objects (%.0f%% withheld)",
                        request.learner, tensor.cells().size(), tensor.objects().size(),
                        100 * fraction),
        0.05);
  const auto with_weight = [](learners::FitOptions o, const std::string& weight) {
    if (!weight.empty()) o.params["lexicon_weight"] = weight;
    return o;
  };
  std::optional<learners::ValidationReport> best;
  std::string weight;
  double auc_without = NAN, loss_without = NAN;
  const double span = 0.4 / static_cast<double>(lexicon_weights.size());
  for (size_t i = 0; i < lexicon_weights.size(); ++i) {
    const double from = 0.05 + span * static_cast<double>(i);
    ROAR_ASSIGN_OR_RETURN(learners::ValidationReport r,
                          learners::Validate(*learner, tensor,
                                             with_weight(fit_options(from, from + span),
                                                         lexicon_weights[i]),
                                             fraction));
    if (lexicon_weights[i] == "0") {
      auc_without = r.auc;
      loss_without = r.calibration.log_loss;
    }
    // The lexicon is kept only when its probabilities are better than
    // without it: a lower held-out log-loss (the promotion's first rule) and
    // an AUC at least as high.
    if (!best || (r.calibration.log_loss < best->calibration.log_loss && r.auc >= best->auc)) {
      best = std::move(r);
      weight = lexicon_weights[i];
    }
  }
  learners::ValidationReport report = std::move(*best);
  if (lexicon_weights.size() > 1) {
    phase(absl::StrFormat("lexicon: validation chose lexicon_weight=%s (held-out log-loss %.4f, "
                          "AUC %.4f; without the lexicon %.4f, %.4f)",
                          weight, report.calibration.log_loss, report.auc, loss_without,
                          auc_without),
          0.44);
  }
  const size_t negatives = report.known_negatives + report.unobserved_sampled;
  if (report.positives < kGateMinPositives || negatives < kGateMinNegatives) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "not enough evidence: %d known cells (%d holding, %d negatives); the validation withheld "
        "%d holding and %d not holding cells (%d known negatives, %d unobserved), the gate needs "
        "at least %d and %d; nothing was promoted",
        tensor.cells().size(), holding, not_holding, report.positives, negatives,
        report.known_negatives, report.unobserved_sampled, kGateMinPositives,
        kGateMinNegatives));
  }
  TrainingResult result;
  const auto& cal = report.calibration;
  const auto& base = report.base_calibration;
  result.metrics = {{kHeldOutAuc, report.auc},
                    {kBaseAuc, report.base_auc},
                    {kLogLoss, cal.log_loss},
                    {kBrier, cal.brier},
                    {kEce, cal.ece},
                    {kBaseLogLoss, base.log_loss},
                    {kBaseBrier, base.brier},
                    {kBaseEce, base.ece},
                    {"withheld", static_cast<double>(report.withheld)},
                    {kHeldOutPositives, static_cast<double>(report.positives)},
                    {kHeldOutKnownNegatives, static_cast<double>(report.known_negatives)},
                    {kHeldOutUnobserved, static_cast<double>(report.unobserved_sampled)}};
  if (std::isfinite(report.metric.value)) result.metrics[report.metric.name] = report.metric.value;
  result.reliability_json = ReliabilityJson(report);

  phase(absl::StrFormat("validation: held-out AUC %.4f (base rate %.4f), log-loss %.4f (base rate "
                        "%.4f), ECE %.4f on %d withheld cells and %d unobserved; fitting",
                        report.auc, report.base_auc, cal.log_loss, base.log_loss, cal.ece,
                        report.withheld, report.unobserved_sampled),
        0.45);
  ROAR_ASSIGN_OR_RETURN(auto model,
                        learner->Fit(tensor, with_weight(fit_options(0.45, 0.85), weight)));
  auto params = model->params();
  result.parameters.insert(params.begin(), params.end());
  result.cells = tensor.cells().size();
  result.objects = static_cast<uint64_t>(tensor.objects().size());

  phase("predicting the unknown cells", 0.85);
  result.predictions = PredictMissing(*model, tensor, request.prediction_min_score, request.prediction_floor,
                                      static_cast<size_t>(request.predictions_per_object));
  return result;
}

// ------------------------------------------------------------ the server's side


std::string SignalName(int sig) {
  const char* abbrev = sigabbrev_np(sig);
  return abbrev != nullptr ? absl::StrCat(sig, " (SIG", abbrev, ")") : absl::StrCat(sig);
}

// Reaps the worker; what its end means when no result came.
absl::Status Reap(pid_t pid, bool killed) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return absl::InternalError(absl::StrCat("waitpid: ", std::strerror(errno)));
  }
  if (killed) return absl::OkStatus();
  if (WIFSIGNALED(status)) {
    return absl::InternalError(absl::StrCat(
        "the training worker (pid ", pid, ") was killed by signal ", SignalName(WTERMSIG(status))));
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) != 0) {
    return absl::InternalError(absl::StrCat("the training worker (pid ", pid,
                                            ") exited with status ", WEXITSTATUS(status)));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::filesystem::path> TrainingWorkerPath(const std::filesystem::path& configured) {
  std::error_code ec;
  if (!configured.empty()) {
    if (::access(configured.c_str(), X_OK) == 0) return configured;
    return absl::NotFoundError(
        absl::StrCat("the training worker '", configured.string(), "' is not executable"));
  }
  std::vector<std::filesystem::path> tried;
  std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) tried.push_back(self.parent_path() / "roar-train-worker");
#ifdef ROAR_TRAIN_WORKER_BUILD_PATH
  tried.emplace_back(ROAR_TRAIN_WORKER_BUILD_PATH);
#endif
  std::string where;
  for (const auto& p : tried) {
    if (::access(p.c_str(), X_OK) == 0) return p;
    absl::StrAppend(&where, where.empty() ? "" : ", ", p.string());
  }
  return absl::NotFoundError(
      absl::StrCat("the training worker roar-train-worker was not found (looked for ", where,
                   "); install it next to roar-server"));
}

absl::StatusOr<TrainingResult> TrainInWorker(const TrainingRequest& request,
                                             const std::filesystem::path& worker,
                                             SteadyClock::time_point deadline,
                                             const std::string& limit, std::stop_token stop,
                                             const WorkerEvents& events) {
  if (stop.stop_requested()) return absl::CancelledError("cancelled");
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0) {
    return absl::InternalError(absl::StrCat("socketpair: ", std::strerror(errno)));
  }
  const int ours = fds[0], theirs = fds[1];

  // The worker: the socket as stdin and stdout, stderr shared (its messages
  // join the server's), nothing else inherited; a session of its own (so
  // that the scheduler charges its time to it, not to the server's session);
  // default signal handling and mask (the server blocks SIGINT and SIGTERM).
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, theirs, 0);
  posix_spawn_file_actions_adddup2(&actions, theirs, 1);
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, defaults;
  sigemptyset(&none);
  sigemptyset(&defaults);
  for (int sig : {SIGINT, SIGTERM, SIGPIPE, SIGHUP, SIGCHLD}) sigaddset(&defaults, sig);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setflags(&attr,
                           POSIX_SPAWN_SETSID | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  std::string path = worker.string();
  char* argv[] = {path.data(), nullptr};
  pid_t pid = -1;
  int spawned = ::posix_spawn(&pid, path.c_str(), &actions, &attr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  ::close(theirs);
  if (spawned != 0) {
    ::close(ours);
    return absl::InternalError(
        absl::StrCat("cannot start the training worker '", path, "': ", std::strerror(spawned)));
  }
  ::fcntl(ours, F_SETFL, ::fcntl(ours, F_GETFL) | O_NONBLOCK);

  // A cancel kills the worker from the cancelling thread; the callback is
  // gone before the worker is reaped, so the pid cannot be reused under it.
  std::atomic<bool> killed{false};
  auto kill_worker = [&] {
    if (!killed.exchange(true)) ::kill(pid, SIGKILL);
  };
  absl::Status status = absl::OkStatus();
  std::optional<TrainingResult> result;
  {
    std::stop_callback on_stop(stop, kill_worker);
    const std::string out = EncodeRequest(request);
    size_t sent = 0;
    std::string in;
    bool open = true;
    while (open && status.ok() && !result) {
      if (SteadyClock::now() >= deadline) {
        kill_worker();
        status = absl::DeadlineExceededError(
            absl::StrCat("exceeded its time limit (", limit, "); the training worker was stopped"));
        break;
      }
      auto wait =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - SteadyClock::now());
      pollfd p{ours, static_cast<short>(POLLIN | (sent < out.size() ? POLLOUT : 0)), 0};
      int ready = ::poll(&p, 1, static_cast<int>(std::clamp<int64_t>(wait.count() + 1, 1, 1000)));
      if (ready < 0 && errno != EINTR) {
        status = absl::InternalError(absl::StrCat("poll: ", std::strerror(errno)));
        break;
      }
      if (ready <= 0) continue;
      if ((p.revents & POLLOUT) && sent < out.size()) {
        ssize_t n = ::send(ours, out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
        if (n > 0) sent += static_cast<size_t>(n);
        if (n < 0 && errno != EAGAIN && errno != EINTR) open = false;  // it died; Reap says how
      }
      if (p.revents & (POLLIN | POLLHUP | POLLERR)) {
        char buf[65536];
        ssize_t n = ::recv(ours, buf, sizeof buf, 0);
        if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
          open = false;
        } else if (n > 0) {
          in.append(buf, static_cast<size_t>(n));
        }
        worker::Event event;
        while (status.ok() && !result) {
          const Taken taken = TakeMessage(&in, &event);
          if (taken == Taken::kNone) break;
          if (taken == Taken::kMalformed) {
            status = absl::InternalError("the training worker sent a malformed message");
            break;
          }
          switch (event.event_case()) {
            case worker::Event::kPhase:
              if (events.phase) events.phase(event.phase().text(), event.phase().progress());
              break;
            case worker::Event::kProgress:
              if (events.progress) events.progress(event.progress());
              break;
            case worker::Event::kError:
              status = StatusOf(event.error());
              if (status.ok()) status = absl::InternalError("the training worker sent an OK error");
              break;
            case worker::Event::kResult:
              result = DecodeResult(*event.mutable_result());
              break;
            case worker::Event::EVENT_NOT_SET:
              status = absl::InternalError("the training worker sent a malformed message");
              break;
          }
        }
      }
    }
    if (!status.ok()) kill_worker();
  }
  ::close(ours);
  const bool stopped = stop.stop_requested();
  // A worker we killed says nothing by its end.
  absl::Status ended = Reap(pid, killed);
  if (stopped) return absl::CancelledError("cancelled");
  if (!status.ok()) return status;
  if (!ended.ok()) return ended;
  if (!result) return absl::InternalError("the training worker ended without a result");
  return std::move(*result);
}

int TrainingWorkerMain(int in, int out) {
  // Dies with the server's training thread; a server that is already gone
  // (re-parented) needs no training.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() == 1) return 1;

  auto fail = [&](const absl::Status& s) {
    worker::Event e;
    e.mutable_error()->set_code(static_cast<int>(s.code()));
    e.mutable_error()->set_message(std::string(s.message()));
    WriteAll(out, Frame(e));
    return 1;
  };
  auto malformed = [&] {
    return fail(absl::InternalError("the training worker received a malformed request"));
  };
  std::string buffer;
  worker::Request message;
  for (;;) {
    const Taken taken = TakeMessage(&buffer, &message);
    if (taken == Taken::kMalformed) return malformed();
    if (taken == Taken::kMessage) break;
    char buf[65536];
    ssize_t n = ::read(in, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return 1;  // the server went away
    buffer.append(buf, static_cast<size_t>(n));
  }
  TrainingRequest request;
  if (!DecodeRequest(message, &request)) return malformed();
  message.Clear();
  // The session's scheduling group (Linux autogroup): with the scheduler's
  // group fairness, the fit's time is charged to this session, not to the
  // server's (where a low priority did not keep it from delaying serving
  // threads); its niceness sets how much it yields to every other session.
  { std::ofstream("/proc/self/autogroup") << std::clamp(request.session_nice, 0, 19); }
  // Within it, the worker keeps the scheduling of the training thread that
  // spawned it (posix_spawn without POSIX_SPAWN_SETSCHEDULER keeps the
  // caller's policy, niceness and processors): the training niceness, on
  // the processors of --training-cpus.
  switch (request.fault) {
    case TrainingFault::kCrash: {
      rlimit no_core{0, 0};
      ::setrlimit(RLIMIT_CORE, &no_core);
      ::raise(SIGSEGV);
      return 1;
    }
    case TrainingFault::kHang:
      for (;;) ::pause();
    case TrainingFault::kNone:
      break;
  }
  absl::StatusOr<TrainingResult> result = Train(request, out);
  if (!result.ok()) return fail(result.status());
  return WriteAll(out, EncodeResult(*result)) ? 0 : 1;
}

double ValidationFraction(double configured, size_t holding_cells) {
  const double wanted = static_cast<double>(kGateMinPositives + 5) /
                        static_cast<double>(std::max<size_t>(1, holding_cells));
  return std::clamp(std::max(configured, wanted), configured, std::max(configured, 0.3));
}

}  // namespace roar::server
