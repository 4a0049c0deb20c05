// Background learning: the training thread, the schedule, a job's phases
// (read; validate, fit and predict in the worker; store and promote), its
// time limit, and administration.
#include "learning/learning.h"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stop_token>
#include <thread>

#include "absl/strings/cord.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "db/learning_store.h"
#include "learning/training_worker.h"
#include "roar/common/log.h"
#include "roar/common/status.h"
#include "roar/learners/learner.h"

namespace roar::server {
namespace asio = boost::asio;
namespace {

using SteadyClock = std::chrono::steady_clock;

absl::StatusOr<int64_t> ParseJobId(const std::string& text) {
  int64_t id = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || id <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("job_id: '", text, "' is not a job id"));
  }
  return id;
}

// Checks a learner name and its parameters before a job is queued, by the
// learner's own rule (Learner::CheckParams: the one Fit applies), so that a
// bad value is refused at the call and no job is made to fail later.
absl::Status CheckLearner(const std::string& name, const std::map<std::string, std::string>& params) {
  auto learner = learners::MakeLearner(name);
  if (!learner.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("learner: '", name, "' is not one of ",
                                                   absl::StrJoin(learners::LearnerNames(), ", ")));
  }
  if (absl::Status s = (*learner)->CheckParams(params); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("parameters of ", name, ": ", s.message()));
  }
  return absl::OkStatus();
}

std::string SnapshotJson(const TrainingData& data, size_t features, const TrainingResult& r) {
  nlohmann::json j;
  j["observations"] = data.observations;
  j["newest_observation_ids"] = data.newest_ids;
  j["cells"] = r.cells;
  j["objects"] = r.objects;
  j["features"] = features;
  return j.dump();
}

// A status that ends a job `skipped` (too little evidence), marked so that
// no other FAILED_PRECONDITION (e.g. from the database) is taken for one.
constexpr const char* kSkipPayload = "type.roar.dev/training-skipped";
absl::Status Skip(absl::Status status) {
  status.SetPayload(kSkipPayload, absl::Cord("skipped"));
  return status;
}
bool IsSkip(const absl::Status& status) { return status.GetPayload(kSkipPayload).has_value(); }

// "3600 s" or "0.25 s".
std::string SecondsText(std::chrono::milliseconds d) {
  return d.count() % 1000 == 0 ? absl::StrCat(d.count() / 1000, " s")
                               : absl::StrFormat("%.3g s", d.count() / 1e3);
}

}  // namespace

// The promotion gate: a candidate is promoted only if, on its held-out
// cells, it beats the no-model baseline (the per-column base rate) in both
// log-loss and AUC, and its skill over that baseline is below the active
// model's in neither — skill, not the raw figures, because each model is
// judged on its own held-out cells and the share of them that hold changes
// as evidence grows: log-loss skill = 1 − log-loss / base log-loss, AUC skill
// = AUC − base AUC. A tie promotes (the same skill with the newer evidence);
// an active model without these figures (from before calibration) is not
// compared.
Promotion DecidePromotion(const std::map<std::string, double>& candidate,
                          const ActiveModel& active) {
  auto get = [](const std::map<std::string, double>& m, const char* name) {
    auto it = m.find(name);
    return it == m.end() ? std::nan("") : it->second;
  };
  const double ll = get(candidate, kLogLoss), auc = get(candidate, kHeldOutAuc);
  const double base_ll = get(candidate, kBaseLogLoss), base_auc = get(candidate, kBaseAuc);
  if (!std::isfinite(ll) || !std::isfinite(auc) || !std::isfinite(base_ll) ||
      !std::isfinite(base_auc) || !(base_ll > 0)) {
    return {false, "its held-out log-loss and AUC could not be measured"};
  }
  if (!(ll < base_ll) || !(auc > base_auc)) {
    return {false, absl::StrFormat("not better than the base rate per column: log-loss %.4f "
                                   "(base rate %.4f), AUC %.4f (base rate %.4f)",
                                   ll, base_ll, auc, base_auc)};
  }
  const double ll_skill = 1 - ll / base_ll, auc_skill = auc - base_auc;
  std::string versus_base = absl::StrFormat(
      "log-loss %.4f < %.4f and AUC %.4f > %.4f of the base rate (skill %.3f, %+.3f)", ll,
      base_ll, auc, base_auc, ll_skill, auc_skill);
  if (active.version == 0) return {true, absl::StrCat(versus_base, "; no model was active")};
  const double a_ll = get(active.metrics, kLogLoss), a_base_ll = get(active.metrics, kBaseLogLoss);
  const double a_auc = get(active.metrics, kHeldOutAuc), a_base_auc = get(active.metrics, kBaseAuc);
  if (!std::isfinite(a_ll) || !std::isfinite(a_base_ll) || !(a_base_ll > 0) ||
      !std::isfinite(a_auc) || !std::isfinite(a_base_auc)) {
    return {true, absl::StrFormat("%s; the active model %d has no calibration figures to compare",
                                  versus_base, active.version)};
  }
  const double a_ll_skill = 1 - a_ll / a_base_ll, a_auc_skill = a_auc - a_base_auc;
  if (auc_skill < a_auc_skill) {
    return {false, absl::StrFormat("AUC skill %+.3f below %+.3f of the active model %d", auc_skill,
                                   a_auc_skill, active.version)};
  }
  if (ll_skill < a_ll_skill) {
    return {false, absl::StrFormat("log-loss skill %.3f below %.3f of the active model %d",
                                   ll_skill, a_ll_skill, active.version)};
  }
  return {true, absl::StrFormat("%s; at least the skill of the active model %d (%.3f, %+.3f)",
                                versus_base, active.version, a_ll_skill, a_auc_skill)};
}

absl::Status LowerPriority(pid_t task, int nice, const std::vector<int>& cpus) {
  if (setpriority(PRIO_PROCESS, static_cast<id_t>(task), nice) != 0) {
    return absl::PermissionDeniedError(
        absl::StrCat("setpriority(", task, ", ", nice, "): ", std::strerror(errno)));
  }
  if (!cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : cpus) CPU_SET(c, &set);
    if (sched_setaffinity(task, sizeof set, &set) != 0) {
      return absl::PermissionDeniedError(
          absl::StrCat("sched_setaffinity(", task, "): ", std::strerror(errno)));
    }
  }
  return absl::OkStatus();
}

struct Learning::Impl {
  Impl(std::string conninfo, LearningOptions o, std::string inst)
      : options(std::move(o)),
        instance(std::move(inst)),
        cpus(ResolveTrainingCpus(options.training_cpus)),
        store(std::move(conninfo), instance,
              [nice = options.training_nice,
               chosen = cpus.ok() ? *cpus : std::vector<int>{}](int pid) {
                return LowerPriority(static_cast<pid_t>(pid), nice, chosen);
              }),
        work(asio::make_work_guard(io)),
        timer(io),
        settle_timer(io) {}

  LearningOptions options;
  std::string instance;
  // The processors of the training work (LearningOptions::training_cpus).
  absl::StatusOr<std::vector<int>> cpus;
  LearningStore store;

  // The training executor: one thread, at low priority.
  asio::io_context io;
  asio::executor_work_guard<asio::io_context::executor_type> work;
  asio::steady_timer timer;
  std::thread thread;

  // The schedule (training thread only).
  uint64_t pending = 0;  // evidence since the last job began
  int scheduled = 0;     // scheduled jobs queued or running
  bool timer_armed = false;
  SteadyClock::time_point last_training = SteadyClock::now();
  // Settling (LearningOptions::retrain_settle): when evidence last arrived,
  // when the count was reached, and the timer that checks again.
  SteadyClock::time_point last_evidence = SteadyClock::now();
  std::optional<SteadyClock::time_point> count_reached_at;
  asio::steady_timer settle_timer;
  bool settle_armed = false;

  // The running job, shared with the RPC threads.
  std::mutex mu;
  std::condition_variable ended;
  int64_t running = 0;
  std::stop_source stop;
  std::string cancel_reason;
  double progress = 0;
  std::vector<std::string> log;
  bool stopping = false;
  bool started = false;
  // Jobs posted to the training thread that have not begun (metrics).
  std::atomic<int> queued{0};

  bool enabled() const { return !options.learners.empty(); }

  void Run() {
    if (absl::Status s = LowerPriority(static_cast<pid_t>(::syscall(SYS_gettid)),
                                       options.training_nice, *cpus);
        !s.ok()) {
      log::Warning("training_priority").Kv("error", s.ToString());
    }
    io.run();
  }

  // ------------------------------------------------------------ schedule

  void MaybeSchedule() {
    if (!enabled() || scheduled > 0) return;
    {
      std::lock_guard lock(mu);
      if (stopping) return;
    }
    if (options.retrain_after_observations > 0 && pending >= options.retrain_after_observations) {
      const auto now = SteadyClock::now();
      if (!count_reached_at) count_reached_at = now;
      const auto due = std::min(last_evidence + options.retrain_settle,
                                *count_reached_at + options.retrain_settle_max);
      if (now < due) {
        ArmSettle(due);
        return;
      }
      if (Unseen()) Queue("evidence");
      return;
    }
    if (pending == 0 || options.retrain_after.count() == 0 || timer_armed) return;
    timer_armed = true;
    timer.expires_at(std::max(SteadyClock::now(), last_training + options.retrain_after));
    timer.async_wait([this](boost::system::error_code ec) {
      timer_armed = false;
      if (ec || scheduled > 0 || pending == 0) return;
      if (Unseen()) Queue("schedule");
    });
  }

  // Checks the schedule again at `due` (the evidence may have settled by
  // then); a later check re-arms it for the next due time.
  void ArmSettle(SteadyClock::time_point due) {
    if (settle_armed) return;
    settle_armed = true;
    settle_timer.expires_at(due);
    settle_timer.async_wait([this](boost::system::error_code ec) {
      settle_armed = false;
      if (!ec) MaybeSchedule();
    });
  }

  // Whether some observation is newer than the newest model: notifications
  // may also count evidence that a job had already read when they arrived.
  // (Asked only once evidence arrived, so an idle server stays quiet.)
  bool Unseen() {
    auto n = store.ObservationsSinceNewestModel();
    if (!n.ok()) return true;  // the job will say what is wrong
    if (*n == 0) {
      pending = 0;
      count_reached_at.reset();  // counted anew from here
    }
    return *n > 0;
  }

  // Queues one job per scheduled learner.
  void Queue(const std::string& trigger) {
    timer.cancel();
    settle_timer.cancel();
    count_reached_at.reset();
    for (const auto& learner : options.learners) {
      JobSpec spec;
      spec.learner = learner;
      spec.trigger = trigger;
      auto job = store.CreateJob(spec, std::chrono::system_clock::now() + std::chrono::seconds(30));
      if (!job.ok()) {
        log::Warning("training_not_scheduled").Kv("error", job.status().ToString());
        return;
      }
      log::Info("training_scheduled")
          .Kv("job", job->first.id())
          .Kv("learner", learner)
          .Kv("trigger", trigger)
          .Kv("pending_evidence", pending);
      ++scheduled;
      Enqueue(std::stoll(job->first.id()), spec);
    }
  }

  void Enqueue(int64_t id, JobSpec spec) {
    ++queued;
    asio::post(io, [this, id, spec = std::move(spec)] { RunJob(id, spec); });
  }

  // ------------------------------------------------------------ a job

  void Log(const std::string& line, double at) {
    std::lock_guard lock(mu);
    log.push_back(line);
    progress = at;
  }

  std::vector<std::string> LogCopy() {
    std::lock_guard lock(mu);
    return log;
  }

  void RunJob(int64_t id, const JobSpec& spec) {
    std::stop_token token;
    {
      std::lock_guard lock(mu);
      --queued;
      if (stopping) return;
      running = id;
      stop = std::stop_source();
      token = stop.get_token();
      cancel_reason = "cancelled";
      progress = 0;
      log.clear();
    }
    auto begun = store.BeginJob(id);
    if (!begun.ok() || !*begun) {
      if (!begun.ok()) log::Warning("training_not_started").Kv("job", id).Kv("error", begun.status().ToString());
      Finished(id, spec);
      return;
    }
    pending = 0;
    count_reached_at.reset();
    last_training = SteadyClock::now();
    log::Info("training_started").Kv("job", id).Kv("learner", spec.learner).Kv("trigger", spec.trigger);
    absl::Status s = Train(id, spec, token);
    if (!s.ok()) {
      // Too little evidence to judge a model ends the job skipped; like a
      // failed or cancelled one, it changed nothing.
      const bool cancelled = s.code() == absl::StatusCode::kCancelled || token.stop_requested();
      const char* state = cancelled ? "cancelled" : IsSkip(s) ? "skipped" : "failed";
      std::string error;
      {
        std::lock_guard lock(mu);
        error = cancelled ? cancel_reason : std::string(s.message());
        log.push_back(error);
      }
      log::Info("training_ended").Kv("job", id).Kv("state", state).Kv("error", error);
      if (absl::Status e = store.EndJob(id, state, error, LogCopy()); !e.ok()) {
        log::Warning("training_end_not_recorded").Kv("job", id).Kv("error", e.ToString());
      }
    }
    Finished(id, spec);
  }

  void Finished(int64_t, const JobSpec& spec) {
    {
      std::lock_guard lock(mu);
      running = 0;
    }
    ended.notify_all();
    if (spec.trigger != "request") --scheduled;
    MaybeSchedule();
  }

  absl::Status Train(int64_t id, const JobSpec& spec, const std::stop_token& stop) {
    const auto t0 = SteadyClock::now();
    auto at = [&] { return std::chrono::duration<double>(SteadyClock::now() - t0).count(); };
    // The time limit: the worker is killed when it comes; the database
    // phases check it between steps.
    const auto deadline = options.time_limit.count() > 0 ? t0 + options.time_limit
                                                         : SteadyClock::time_point::max();
    const std::string limit =
        absl::StrCat("--training-time-limit ", SecondsText(options.time_limit));
    auto within_limit = [&]() -> absl::Status {
      if (stop.stop_requested()) return absl::CancelledError("cancelled");
      if (SteadyClock::now() < deadline) return absl::OkStatus();
      return absl::DeadlineExceededError(absl::StrCat("exceeded its time limit (", limit, ")"));
    };
    auto phase = [&](const std::string& text, double progress_at) {
      Log(absl::StrFormat("%.2f s: %s", at(), text), progress_at);
      if (absl::Status s = store.UpdateJob(id, progress_at, LogCopy()); !s.ok()) {
        log::Warning("training_progress_not_recorded").Kv("job", id).Kv("error", s.ToString());
      }
    };

    phase("reading the training data", 0.01);
    ROAR_ASSIGN_OR_RETURN(std::filesystem::path worker, TrainingWorkerPath(options.worker));
    ROAR_ASSIGN_OR_RETURN(TrainingData data, store.LoadTrainingData());
    if (data.facts.empty()) return Skip(absl::FailedPreconditionError("no facts to learn from"));
    ROAR_RETURN_IF_ERROR(within_limit());

    // Validation, fit and prediction run in the worker process. Its progress
    // goes to memory (GetJob shows it) and, at most once a second, to the
    // job's row.
    TrainingRequest request;
    request.learner = spec.learner;
    request.parameters = spec.parameters;
    request.validation_fraction = options.validation_fraction;
    request.prediction_floor = options.prediction_floor;
    request.prediction_min_score = options.prediction_min_score;
    request.predictions_per_object = options.predictions_per_object;
    request.fault = options.fault;
    request.session_nice = options.training_nice;
    request.lexicon = options.lexicon;
    request.lexicon_dir = options.lexicon_dir.string();
    request.facts = std::move(data.facts);
    const size_t features = data.features.size();
    request.features = std::move(data.features);
    auto last_write = SteadyClock::now();
    WorkerEvents events;
    events.phase = phase;
    events.progress = [&](double p) {
      {
        std::lock_guard lock(mu);
        progress = p;
      }
      if (SteadyClock::now() - last_write > std::chrono::seconds(1)) {
        last_write = SteadyClock::now();
        (void)store.UpdateJob(id, p, LogCopy());
      }
    };
    absl::StatusOr<TrainingResult> worked =
        TrainInWorker(request, worker, deadline, limit, stop, events);
    // The worker refuses too little evidence with FAILED_PRECONDITION: the job is skipped.
    if (worked.status().code() == absl::StatusCode::kFailedPrecondition) {
      return Skip(worked.status());
    }
    ROAR_ASSIGN_OR_RETURN(TrainingResult trained, std::move(worked));
    request = TrainingRequest();
    ROAR_RETURN_IF_ERROR(within_limit());

    const auto& predictions = trained.predictions;
    phase(absl::StrFormat("storing the model and %d predictions", predictions.size()), 0.9);
    ModelRecord record;
    record.learner = spec.learner;
    record.parameters = trained.parameters;
    record.training_size = trained.cells;
    record.data_snapshot = SnapshotJson(data, features, trained);
    record.metrics = trained.metrics;
    record.reliability_json = trained.reliability_json;
    auto rule = [&](const ActiveModel& active) {
      return DecidePromotion(trained.metrics, active);
    };
    auto write_started = SteadyClock::now();
    std::string outcome;
    auto describe = [&](const StoredModel& s) {
      double copy_s = std::chrono::duration<double>(SteadyClock::now() - write_started).count();
      outcome = absl::StrFormat("%.2f s: model %d %s: %s; %d predictions written in %.2f s%s",
                                at(), s.version, s.promotion.promote ? "promoted" : "rejected",
                                s.promotion.reason, predictions.size(), copy_s,
                                s.pruned > 0 ? absl::StrCat("; predictions of ", s.pruned,
                                                            " older models pruned")
                                             : "");
      return outcome;
    };
    ROAR_ASSIGN_OR_RETURN(
        StoredModel stored,
        store.StoreModel(id, record, predictions, rule, options.model_retention, stop, LogCopy(),
                         describe));
    double write_s = std::chrono::duration<double>(SteadyClock::now() - write_started).count();
    Log(outcome, 1.0);
    log::Info("training_ended")
        .Kv("job", id)
        .Kv("state", "succeeded")
        .Kv("model_version", stored.version)
        .Kv("promoted", stored.promotion.promote)
        .Kv("reason", stored.promotion.reason)
        .Kv("predictions", predictions.size())
        .Kv("predictions_per_s", write_s > 0 ? predictions.size() / write_s : 0)
        .Kv("seconds", at());
    if (stored.pruned > 0) {
      log::Info("predictions_pruned").Kv("models", stored.pruned).Kv("retention", options.model_retention);
    }
    return absl::OkStatus();
  }

  // The job's row, with the live progress and log when it runs here.
  void Overlay(v1::Job* job) {
    std::lock_guard lock(mu);
    if (running == 0 || job->id() != std::to_string(running) ||
        job->state() != v1::JOB_STATE_RUNNING) {
      return;
    }
    job->set_progress(std::max(job->progress(), progress));
    job->clear_log();
    for (const auto& line : log) job->add_log(line);
  }
};

Learning::Learning(std::string conninfo, LearningOptions options, std::string instance)
    : impl_(std::make_unique<Impl>(std::move(conninfo), std::move(options), std::move(instance))) {}

Learning::~Learning() { Stop(); }

absl::Status Learning::Start() {
  if (!impl_->cpus.ok()) return impl_->cpus.status();
  ROAR_ASSIGN_OR_RETURN(int64_t interrupted, impl_->store.Open());
  if (interrupted > 0) log::Warning("training_jobs_interrupted").Kv("jobs", interrupted);
  if (impl_->enabled()) {
    ROAR_ASSIGN_OR_RETURN(int64_t unseen, impl_->store.ObservationsSinceNewestModel());
    impl_->pending = static_cast<uint64_t>(unseen);
  }
  log::Info("learning_started")
      .Kv("learners", impl_->enabled() ? absl::StrJoin(impl_->options.learners, ",") : "off")
      .Kv("unseen_observations", impl_->pending)
      .Kv("retrain_after_observations", impl_->options.retrain_after_observations)
      .Kv("retrain_settle_ms", impl_->options.retrain_settle.count())
      .Kv("retrain_settle_max_ms", impl_->options.retrain_settle_max.count())
      .Kv("retrain_after_s", impl_->options.retrain_after.count());
  impl_->started = true;
  impl_->thread = std::thread([impl = impl_.get()] { impl->Run(); });
  asio::post(impl_->io, [impl = impl_.get()] { impl->MaybeSchedule(); });
  return absl::OkStatus();
}

void Learning::Stop() {
  {
    std::lock_guard lock(impl_->mu);
    if (impl_->stopping) return;
    impl_->stopping = true;
    impl_->cancel_reason = "cancelled: the server stopped";
    impl_->stop.request_stop();
  }
  if (!impl_->started) return;
  if (absl::Status s = impl_->store.CancelQueuedJobsOfThisServer(
          "cancelled: the server stopped before the job started");
      !s.ok()) {
    log::Warning("training_jobs_not_cancelled").Kv("error", s.ToString());
  }
  asio::post(impl_->io, [impl = impl_.get()] {
    impl->timer.cancel();
    impl->settle_timer.cancel();
  });
  impl_->work.reset();
  impl_->thread.join();
}

Learning::JobCounts Learning::Jobs() const {
  JobCounts counts;
  counts.queued = std::max(0, impl_->queued.load());
  std::lock_guard lock(impl_->mu);
  counts.running = impl_->running != 0 ? 1 : 0;
  return counts;
}

void Learning::OnEvidence(size_t count) {
  if (!impl_->enabled() || count == 0) return;
  asio::post(impl_->io, [impl = impl_.get(), count] {
    impl->pending += count;
    impl->last_evidence = SteadyClock::now();
    impl->MaybeSchedule();
  });
}

absl::StatusOr<v1::StartTrainingResponse> Learning::StartTraining(
    const v1::StartTrainingRequest& request, Deadline deadline) {
  if (!impl_->enabled()) {
    return absl::FailedPreconditionError(
        "learning is off on this server (roar-server --learners off)");
  }
  JobSpec spec;
  spec.learner = request.learner().empty() ? impl_->options.learners.front() : request.learner();
  spec.parameters.insert(request.parameters().begin(), request.parameters().end());
  spec.request_id = request.request_id();
  if (spec.request_id.size() > 200) {
    return absl::InvalidArgumentError("request_id: at most 200 characters");
  }
  ROAR_RETURN_IF_ERROR(CheckLearner(spec.learner, spec.parameters));
  {
    std::lock_guard lock(impl_->mu);
    if (impl_->stopping) return absl::UnavailableError("the server is stopping");
  }
  ROAR_ASSIGN_OR_RETURN(auto job, impl_->store.CreateJob(spec, deadline));
  if (job.second) impl_->Enqueue(std::stoll(job.first.id()), spec);
  v1::StartTrainingResponse resp;
  resp.set_job_id(job.first.id());
  return resp;
}

absl::StatusOr<v1::Job> Learning::GetJob(const v1::GetJobRequest& request, Deadline deadline) {
  ROAR_ASSIGN_OR_RETURN(int64_t id, ParseJobId(request.job_id()));
  ROAR_ASSIGN_OR_RETURN(v1::Job job, impl_->store.GetJob(id, deadline));
  impl_->Overlay(&job);
  return job;
}

absl::StatusOr<v1::ListJobsResponse> Learning::ListJobs(const v1::ListJobsRequest& request,
                                                        Deadline deadline) {
  if (request.limit() > 1000) return absl::InvalidArgumentError("limit: at most 1000");
  ROAR_ASSIGN_OR_RETURN(v1::ListJobsResponse resp, impl_->store.ListJobs(request.limit(), deadline));
  for (auto& job : *resp.mutable_jobs()) impl_->Overlay(&job);
  return resp;
}

absl::StatusOr<v1::Job> Learning::CancelJob(const v1::CancelJobRequest& request,
                                            Deadline deadline) {
  ROAR_ASSIGN_OR_RETURN(int64_t id, ParseJobId(request.job_id()));
  // Stops the job if it runs here, and waits for it to end.
  auto stop_running = [&] {
    std::unique_lock lock(impl_->mu);
    if (impl_->running != id) return false;
    impl_->cancel_reason = "cancelled by request";
    impl_->stop.request_stop();
    impl_->ended.wait_until(lock, deadline - std::chrono::milliseconds(200),
                            [&] { return impl_->running != id; });
    return true;
  };
  bool here = stop_running();
  if (!here) {
    ROAR_ASSIGN_OR_RETURN(bool cancelled,
                          impl_->store.CancelQueuedJob(id, "cancelled by request", deadline));
    // It may have begun in between.
    if (!cancelled) here = stop_running();
  }
  ROAR_ASSIGN_OR_RETURN(v1::Job job, impl_->store.GetJob(id, deadline));
  impl_->Overlay(&job);
  switch (job.state()) {
    case v1::JOB_STATE_SUCCEEDED:
    case v1::JOB_STATE_FAILED:
    case v1::JOB_STATE_SKIPPED:
      return absl::FailedPreconditionError(absl::StrCat(
          "job ", id, " already ",
          job.state() == v1::JOB_STATE_SUCCEEDED
              ? "succeeded"
              : (job.state() == v1::JOB_STATE_SKIPPED ? "ended skipped" : "failed")));
    case v1::JOB_STATE_RUNNING:
      if (!here) {
        return absl::FailedPreconditionError(
            absl::StrCat("job ", id, " runs on another server; cancel it there"));
      }
      break;  // still stopping when the deadline came
    default:
      break;
  }
  return job;
}

absl::StatusOr<v1::ListModelsResponse> Learning::ListModels(const v1::ListModelsRequest& request,
                                                            Deadline deadline) {
  return impl_->store.ListModels(request.limit(), deadline);
}

absl::StatusOr<v1::Model> Learning::ActivateModel(const v1::ActivateModelRequest& request,
                                                  Deadline deadline) {
  if (request.version() <= 0) return absl::InvalidArgumentError("version: required (> 0)");
  return impl_->store.Activate(request.version(), deadline);
}

absl::StatusOr<v1::Model> Learning::RollbackModel(const v1::RollbackModelRequest&,
                                                  Deadline deadline) {
  return impl_->store.Rollback(deadline);
}

}  // namespace roar::server
