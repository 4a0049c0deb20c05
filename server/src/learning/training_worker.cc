// The training worker process and the server's side of it: spawning, the
// wire format on the socket between them, limits and the worker's fate.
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
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "roar/common/status.h"
#include "roar/learners/evaluation.h"
#include "roar/learners/learner.h"

extern char** environ;

namespace roar::server {
namespace {

using SteadyClock = std::chrono::steady_clock;

// ------------------------------------------------------------ wire format
// A message is a type byte, a u64 payload length and the payload; numbers
// are in host byte order (both ends are this machine), strings are a u64
// length and the bytes.
enum MessageType : char {
  kRequest = 'q',
  kPhase = 'l',     // string text, double progress
  kProgress = 'p',  // double progress
  kResult = 'r',
  kError = 'e',  // u64 status code, string message
};

class Writer {
 public:
  void U64(uint64_t v) { Raw(&v, sizeof v); }
  void F64(double v) { Raw(&v, sizeof v); }
  void Str(const std::string& s) {
    U64(s.size());
    out_.append(s);
  }
  // A map: its size, then each key and value.
  template <typename Value>
  void Map(const std::map<std::string, Value>& m) {
    U64(m.size());
    for (const auto& [k, v] : m) {
      Str(k);
      Put(v);
    }
  }
  // A cell: its object, action and role, then two numbers.
  void Cell(const std::string& object, const std::string& action, const std::string& role,
            double x, double y) {
    Str(object);
    Str(action);
    Str(role);
    F64(x);
    F64(y);
  }
  // The framed message.
  std::string Frame(MessageType type) const {
    std::string m(1, type);
    uint64_t n = out_.size();
    m.append(reinterpret_cast<const char*>(&n), sizeof n);
    m.append(out_);
    return m;
  }

 private:
  void Put(const std::string& s) { Str(s); }
  void Put(double v) { F64(v); }
  void Raw(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
  std::string out_;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}
  bool U64(uint64_t* v) { return Raw(v, sizeof *v); }
  bool F64(double* v) { return Raw(v, sizeof *v); }
  // The count of a list whose items take at least `min_bytes` each: no more
  // than what is left can hold (a bad count fails here, before anything is
  // allocated for it).
  bool Count(uint64_t* n, size_t min_bytes) { return U64(n) && *n <= in_.size() / min_bytes; }
  bool Str(std::string* s) {
    uint64_t n = 0;
    if (!U64(&n) || n > in_.size()) return false;
    s->assign(in_.substr(0, n));
    in_.remove_prefix(n);
    return true;
  }
  template <typename Value>
  bool Map(std::map<std::string, Value>* m) {
    uint64_t n = 0;
    if (!U64(&n)) return false;
    for (uint64_t i = 0; i < n; ++i) {
      std::string k;
      Value v{};
      if (!Str(&k) || !Get(&v)) return false;
      (*m)[k] = std::move(v);
    }
    return true;
  }
  bool Cell(std::string* object, std::string* action, std::string* role, double* x, double* y) {
    return Str(object) && Str(action) && Str(role) && F64(x) && F64(y);
  }
  bool done() const { return in_.empty(); }

 private:
  bool Get(std::string* s) { return Str(s); }
  bool Get(double* v) { return F64(v); }
  bool Raw(void* p, size_t n) {
    if (in_.size() < n) return false;
    std::memcpy(p, in_.data(), n);
    in_.remove_prefix(n);
    return true;
  }
  std::string_view in_;
};

// The fewest bytes a cell (three strings, two numbers) and a feature (two
// strings, a number) take.
constexpr size_t kMinCellBytes = 5 * sizeof(uint64_t);
constexpr size_t kMinFeatureBytes = 3 * sizeof(uint64_t);

// Takes one complete message off the front of `buffer`, if there is one.
bool TakeMessage(std::string* buffer, char* type, std::string* payload) {
  constexpr size_t kHeader = 1 + sizeof(uint64_t);
  if (buffer->size() < kHeader) return false;
  uint64_t n = 0;
  std::memcpy(&n, buffer->data() + 1, sizeof n);
  if (buffer->size() - kHeader < n) return false;
  *type = (*buffer)[0];
  payload->assign(*buffer, kHeader, n);
  buffer->erase(0, kHeader + n);
  return true;
}

std::string EncodeRequest(const TrainingRequest& r) {
  Writer w;
  w.Str(r.learner);
  w.Map(r.parameters);
  w.F64(r.validation_fraction);
  w.F64(r.prediction_floor);
  w.F64(r.prediction_min_score);
  w.U64(r.predictions_per_object);
  w.U64(static_cast<uint64_t>(r.fault));
  w.U64(static_cast<uint64_t>(r.session_nice));
  w.U64(r.facts.size());
  for (const auto& f : r.facts) w.Cell(f.object, f.action, f.role, f.score, f.weight);
  w.U64(r.features.size());
  for (const auto& f : r.features) {
    w.Str(f.object);
    w.Str(f.feature);
    w.F64(f.value);
  }
  return w.Frame(kRequest);
}

bool DecodeRequest(std::string_view payload, TrainingRequest* r) {
  Reader in(payload);
  uint64_t n = 0, fault = 0, nice = 0;
  if (!in.Str(&r->learner) || !in.Map(&r->parameters) || !in.F64(&r->validation_fraction) ||
      !in.F64(&r->prediction_floor) ||
      !in.F64(&r->prediction_min_score) || !in.U64(&r->predictions_per_object) || !in.U64(&fault) ||
      !in.U64(&nice) || !in.Count(&n, kMinCellBytes)) {
    return false;
  }
  r->fault = static_cast<TrainingFault>(fault);
  r->session_nice = static_cast<int>(nice);
  r->facts.resize(n);
  for (auto& f : r->facts) {
    if (!in.Cell(&f.object, &f.action, &f.role, &f.score, &f.weight)) return false;
  }
  if (!in.Count(&n, kMinFeatureBytes)) return false;
  r->features.resize(n);
  for (auto& f : r->features) {
    if (!in.Str(&f.object) || !in.Str(&f.feature) || !in.F64(&f.value)) return false;
  }
  return in.done();
}

std::string EncodeResult(const TrainingResult& r) {
  Writer w;
  w.Map(r.metrics);
  w.Map(r.parameters);
  w.U64(r.cells);
  w.U64(r.objects);
  w.U64(r.predictions.size());
  for (const auto& p : r.predictions) w.Cell(p.object, p.action, p.role, p.score, p.confidence);
  w.Str(r.reliability_json);
  return w.Frame(kResult);
}

bool DecodeResult(std::string_view payload, TrainingResult* r) {
  Reader in(payload);
  uint64_t n = 0;
  if (!in.Map(&r->metrics) || !in.Map(&r->parameters) ||
      !in.U64(&r->cells) || !in.U64(&r->objects) || !in.Count(&n, kMinCellBytes)) {
    return false;
  }
  r->predictions.resize(n);
  for (auto& p : r->predictions) {
    if (!in.Cell(&p.object, &p.action, &p.role, &p.score, &p.confidence)) return false;
  }
  return in.Str(&r->reliability_json) && in.done();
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
    Writer w;
    w.Str(text);
    w.F64(progress);
    WriteAll(out, w.Frame(kPhase));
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
      Writer w;
      w.F64(from + (to - from) * std::clamp(f, 0.0, 1.0));
      WriteAll(out, w.Frame(kProgress));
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
  phase(absl::StrFormat("validating %s on %d cells of %d objects (%.0f%% withheld)",
                        request.learner, tensor.cells().size(), tensor.objects().size(),
                        100 * fraction),
        0.05);
  ROAR_ASSIGN_OR_RETURN(learners::ValidationReport report,
                        learners::Validate(*learner, tensor, fit_options(0.05, 0.45), fraction));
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
  ROAR_ASSIGN_OR_RETURN(auto model, learner->Fit(tensor, fit_options(0.45, 0.85)));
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
        char type = 0;
        std::string payload;
        while (status.ok() && !result && TakeMessage(&in, &type, &payload)) {
          Reader r(payload);
          std::string text;
          double progress = 0;
          uint64_t code = 0;
          switch (type) {
            case kPhase:
              if (r.Str(&text) && r.F64(&progress) && events.phase) events.phase(text, progress);
              break;
            case kProgress:
              if (r.F64(&progress) && events.progress) events.progress(progress);
              break;
            case kError:
              if (r.U64(&code) && r.Str(&text)) {
                status = absl::Status(static_cast<absl::StatusCode>(code), text);
              } else {
                status = absl::InternalError("the training worker sent a malformed error");
              }
              break;
            case kResult:
              result.emplace();
              if (!DecodeResult(payload, &*result)) {
                result.reset();
                status = absl::InternalError("the training worker sent a malformed result");
              }
              break;
            default:
              status = absl::InternalError("the training worker sent a malformed message");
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

  std::string buffer;
  char type = 0;
  std::string payload;
  while (!TakeMessage(&buffer, &type, &payload)) {
    char buf[65536];
    ssize_t n = ::read(in, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return 1;  // the server went away
    buffer.append(buf, static_cast<size_t>(n));
  }
  TrainingRequest request;
  auto fail = [&](const absl::Status& s) {
    Writer w;
    w.U64(static_cast<uint64_t>(s.code()));
    w.Str(std::string(s.message()));
    WriteAll(out, w.Frame(kError));
    return 1;
  };
  if (type != kRequest || !DecodeRequest(payload, &request)) {
    return fail(absl::InternalError("the training worker received a malformed request"));
  }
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
