// Training jobs, training data, models and predictions in PostgreSQL.
#include "db/learning_store.h"

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <mutex>
#include <nlohmann/json.hpp>
#include <pqxx/pqxx>

#include "absl/strings/str_cat.h"
#include "db/pg_status.h"
#include "roar/common/log.h"
#include "roar/common/status.h"

namespace roar::server {
namespace {

using Clock = std::chrono::system_clock;
using Json = nlohmann::json;

// Sets the timestamp `mutable_ts()` returns from epoch seconds; a NULL leaves
// it unset (mutable_ would mark it present).
template <typename MutableTs>
void ToTimestamp(const pqxx::field& epoch_seconds, MutableTs mutable_ts) {
  if (epoch_seconds.is_null()) return;
  google::protobuf::Timestamp* ts = mutable_ts();
  double s = epoch_seconds.as<double>(), whole = std::floor(s);
  ts->set_seconds(static_cast<int64_t>(whole));
  ts->set_nanos(static_cast<int32_t>((s - whole) * 1e9));
}

// A jsonb object of names to strings as a map (non-string values as JSON).
template <typename Map>
void ParseStringMap(const std::string& text, Map* out) {
  Json j = Json::parse(text, nullptr, false);
  if (!j.is_object()) return;
  for (const auto& [k, v] : j.items()) (*out)[k] = v.is_string() ? v.template get<std::string>() : v.dump();
}

// A jsonb object of names to numbers as a map (other values left out).
template <typename Map>
void ParseNumberMap(const std::string& text, Map* out) {
  Json j = Json::parse(text, nullptr, false);
  if (!j.is_object()) return;
  for (const auto& [k, v] : j.items()) {
    if (v.is_number()) (*out)[k] = v.template get<double>();
  }
}

std::string LogJson(const std::vector<std::string>& log) { return Json(log).dump(); }

// The statement timeout of what is left of `deadline`.
absl::StatusOr<std::string> TimeoutFor(Clock::time_point deadline) {
  auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  if (ms <= 0) return absl::DeadlineExceededError("deadline exceeded before the database was asked");
  return absl::StrCat("SET LOCAL statement_timeout = ", std::min<int64_t>(ms, 600000));
}

constexpr const char* kJobColumns =
    "SELECT id, learner, parameters::text, trigger, state, progress, array_to_json(log)::text, "
    "coalesce(error, ''), coalesce(model_version, 0), extract(epoch FROM created_at), "
    "extract(epoch FROM started_at), extract(epoch FROM finished_at) FROM roar.training_jobs ";

v1::JobState JobStateOf(const std::string& s) {
  if (s == "queued") return v1::JOB_STATE_QUEUED;
  if (s == "running") return v1::JOB_STATE_RUNNING;
  if (s == "succeeded") return v1::JOB_STATE_SUCCEEDED;
  if (s == "failed") return v1::JOB_STATE_FAILED;
  if (s == "cancelled") return v1::JOB_STATE_CANCELLED;
  if (s == "skipped") return v1::JOB_STATE_SKIPPED;
  return v1::JOB_STATE_UNSPECIFIED;
}

v1::Job JobOf(const pqxx::row& r) {
  v1::Job job;
  job.set_id(std::to_string(r[0].as<int64_t>()));
  job.set_learner(r[1].as<std::string>());
  ParseStringMap(r[2].as<std::string>(), job.mutable_parameters());
  job.set_trigger(r[3].as<std::string>());
  job.set_state(JobStateOf(r[4].as<std::string>()));
  job.set_progress(r[5].as<double>());
  Json log = Json::parse(r[6].as<std::string>(), nullptr, false);
  if (log.is_array()) {
    for (const auto& line : log) {
      if (line.is_string()) job.add_log(line.get<std::string>());
    }
  }
  job.set_error(r[7].as<std::string>());
  job.set_model_version(r[8].as<int64_t>());
  ToTimestamp(r[9], [&] { return job.mutable_created_at(); });
  ToTimestamp(r[10], [&] { return job.mutable_started_at(); });
  ToTimestamp(r[11], [&] { return job.mutable_finished_at(); });
  return job;
}

constexpr const char* kModelColumns =
    "SELECT version, learner, parameters::text, training_size, data_snapshot::text, "
    "metrics::text, extract(epoch FROM trained_at), active, status, coalesce(reason, ''), "
    "prediction_count, predictions_pruned_at IS NOT NULL, calibration::text FROM roar.models ";

// Reliability bins from the JSON array of a model's calibration column.
void ParseBins(const Json& bins, google::protobuf::RepeatedPtrField<v1::ReliabilityBin>* out) {
  if (!bins.is_array()) return;
  for (const Json& b : bins) {
    if (!b.is_object()) continue;
    auto* bin = out->Add();
    bin->set_lower(b.value("lower", 0.0));
    bin->set_upper(b.value("upper", 0.0));
    bin->set_mean_predicted(b.value("mean_predicted", 0.0));
    bin->set_observed_rate(b.value("observed_rate", 0.0));
    bin->set_weight(b.value("weight", 0.0));
    bin->set_count(b.value("count", uint64_t{0}));
  }
}

v1::Model ModelOf(const pqxx::row& r) {
  v1::Model m;
  m.set_version(r[0].as<int64_t>());
  m.set_learner(r[1].as<std::string>());
  ParseStringMap(r[2].as<std::string>(), m.mutable_parameters());
  m.set_training_size(r[3].as<uint64_t>());
  m.set_data_snapshot(r[4].as<std::string>());
  ParseNumberMap(r[5].as<std::string>(), m.mutable_metrics());
  ToTimestamp(r[6], [&] { return m.mutable_trained_at(); });
  m.set_active(r[7].as<bool>());
  m.set_status(r[8].as<std::string>());
  m.set_reason(r[9].as<std::string>());
  m.set_prediction_count(r[10].as<uint64_t>());
  m.set_predictions_pruned(r[11].as<bool>());
  Json calibration = Json::parse(r[12].as<std::string>(), nullptr, /*allow_exceptions=*/false);
  if (calibration.is_object()) {
    ParseBins(calibration.value("model", Json()), m.mutable_reliability());
    ParseBins(calibration.value("base_rate", Json()), m.mutable_base_rate_reliability());
  }
  return m;
}

// Retention: the model rows stay (the history); the predictions of all but
// the $1 newest models and the active one go.
constexpr const char* kPrune =
    "WITH doomed AS ("
    "  SELECT version FROM roar.models WHERE NOT active AND predictions_pruned_at IS NULL"
    "     AND version NOT IN (SELECT version FROM roar.models ORDER BY version DESC LIMIT $1)),"
    " gone AS (DELETE FROM roar.predictions p USING doomed d WHERE p.model_version = d.version)"
    " UPDATE roar.models m SET predictions_pruned_at = now() FROM doomed d"
    " WHERE m.version = d.version RETURNING m.version";

absl::StatusOr<v1::Model> ModelRow(pqxx::transaction_base& tx, int64_t version) {
  pqxx::result r = tx.exec_params(std::string(kModelColumns) + "WHERE version = $1", version);
  if (r.empty()) return absl::NotFoundError(absl::StrCat("model ", version, " does not exist"));
  return ModelOf(r[0]);
}

}  // namespace

std::string LearningApplicationName(const std::string& instance) {
  return "roar-learning " + instance;
}

// One connection, used by one caller at a time, reopened after it broke.
class LearningSession {
 public:
  // `on_connect` runs on every new connection (may be empty).
  LearningSession(const std::string* conninfo, const std::string* application_name,
                  std::function<void(pqxx::connection&)> on_connect = {})
      : conninfo_(conninfo),
        application_name_(application_name),
        on_connect_(std::move(on_connect)) {}

  // Runs `body(tx)` in one transaction of type Tx (with the deadline as
  // statement timeout, when given); maps errors by SQLSTATE.
  template <typename Tx = pqxx::work, typename Body>
  absl::Status Run(const char* what, std::optional<Clock::time_point> deadline, Body&& body) {
    std::lock_guard lock(mu_);
    try {
      if (conn_ == nullptr || !conn_->is_open()) {
        conn_.reset();
        auto c = std::make_unique<pqxx::connection>(*conninfo_);
        pqxx::nontransaction n(*c);
        n.exec("SET application_name = " + n.quote(*application_name_));
        n.commit();
        if (on_connect_) on_connect_(*c);
        conn_ = std::move(c);
      }
      Tx tx(*conn_);
      if (deadline) {
        ROAR_ASSIGN_OR_RETURN(std::string timeout, TimeoutFor(*deadline));
        tx.exec(timeout);
      }
      ROAR_RETURN_IF_ERROR(body(tx));
      tx.commit();
      return absl::OkStatus();
    } catch (...) {
      absl::Status s = StatusFromCurrentException(what);
      if (s.code() == absl::StatusCode::kUnavailable) conn_.reset();
      return s;
    }
  }

 private:
  const std::string* conninfo_;
  const std::string* application_name_;
  std::function<void(pqxx::connection&)> on_connect_;
  std::mutex mu_;
  std::unique_ptr<pqxx::connection> conn_;
};

// Gives the backend of a training connection the training thread's
// niceness and processors (`lower`), so that the database work of a job
// (reading the facts, COPY) yields the processor to serving as the fit does.
// Only possible when the backend is a process of this machine we may renice
// (the embedded cluster runs as our user, or as postgres under root); a
// remote or foreign backend keeps its priority.
void LowerBackendPriority(pqxx::connection& c, const LearningStore::LowerBackend& lower) {
  static std::atomic<bool> warned{false};
  pqxx::nontransaction n(c);
  const bool local = n.exec1("SELECT inet_server_addr() IS NULL OR inet_server_addr() = "
                             "inet_client_addr()")[0]
                         .as<bool>();
  const int pid = n.exec1("SELECT pg_backend_pid()")[0].as<int>();
  n.commit();
  absl::Status lowered =
      local ? lower(pid) : absl::FailedPreconditionError("the database is on another host");
  if (!lowered.ok() && !warned.exchange(true)) {
    log::Info("training_backend_priority_kept").Kv("pid", pid).Kv("error", lowered.ToString());
  }
}

struct LearningStore::Impl {
  explicit Impl(LowerBackend lower) : lower_backend(std::move(lower)) {}
  std::string conninfo;
  std::string instance;
  std::string application_name;
  LowerBackend lower_backend;
  // Administration (RPC threads, one call at a time) and the training thread.
  LearningSession admin{&conninfo, &application_name};
  LearningSession training{&conninfo, &application_name, [this](pqxx::connection& c) {
                             if (lower_backend) LowerBackendPriority(c, lower_backend);
                           }};
};

LearningStore::LearningStore(std::string conninfo, std::string instance,
                             LowerBackend lower_backend)
    : impl_(std::make_unique<Impl>(std::move(lower_backend))) {
  impl_->conninfo = std::move(conninfo);
  impl_->instance = std::move(instance);
  impl_->application_name = LearningApplicationName(impl_->instance);
}

LearningStore::~LearningStore() = default;

absl::StatusOr<int64_t> LearningStore::Open() {
  int64_t marked = 0;
  ROAR_RETURN_IF_ERROR(impl_->training.Run(
      "marking interrupted training jobs", std::nullopt, [&](pqxx::work& tx) {
        pqxx::result r = tx.exec_params(
            "UPDATE roar.training_jobs j SET state = 'failed', finished_at = now(), "
            "  error = 'interrupted: its server (instance ' || j.server_instance || "
            "          ') stopped before it finished', "
            "  log = j.log || ('interrupted: found unfinished by instance ' || $1::text) "
            "WHERE state IN ('queued', 'running') AND server_instance <> $1 "
            "  AND NOT EXISTS (SELECT 1 FROM pg_stat_activity a "
            "                   WHERE a.application_name = 'roar-learning ' || j.server_instance) "
            "RETURNING id",
            impl_->instance);
        marked = static_cast<int64_t>(r.size());
        return absl::OkStatus();
      }));
  return marked;
}

absl::StatusOr<int64_t> LearningStore::ObservationsSinceNewestModel() {
  int64_t n = 0;
  ROAR_RETURN_IF_ERROR(
      impl_->training.Run("counting new observations", std::nullopt, [&](pqxx::work& tx) {
        n = tx.exec1(
                  "SELECT (SELECT count(*) FROM roar.observations) - coalesce((SELECT "
                  "(data_snapshot->>'observations')::bigint FROM roar.models "
                  "ORDER BY version DESC LIMIT 1), 0)")[0]
                .as<int64_t>();
        return absl::OkStatus();
      }));
  return std::max<int64_t>(0, n);
}

absl::StatusOr<std::pair<v1::Job, bool>> LearningStore::CreateJob(const JobSpec& spec,
                                                                  Deadline deadline) {
  std::pair<v1::Job, bool> out;
  ROAR_RETURN_IF_ERROR(impl_->admin.Run("creating a training job", deadline, [&](pqxx::work& tx) {
    pqxx::result inserted = tx.exec_params(
        "INSERT INTO roar.training_jobs (learner, parameters, trigger, server_instance, "
        "request_id) VALUES ($1, $2::jsonb, $3, $4, nullif($5, '')) "
        "ON CONFLICT (request_id) DO NOTHING RETURNING id",
        spec.learner, Json(spec.parameters).dump(), spec.trigger, impl_->instance,
        spec.request_id);
    out.second = !inserted.empty();
    pqxx::result r =
        out.second
            ? tx.exec_params(std::string(kJobColumns) + "WHERE id = $1", inserted[0][0].as<int64_t>())
            : tx.exec_params(std::string(kJobColumns) + "WHERE request_id = $1", spec.request_id);
    if (r.empty()) return absl::AbortedError("training job request id conflict; retry");
    out.first = JobOf(r[0]);
    return absl::OkStatus();
  }));
  return out;
}

absl::StatusOr<v1::Job> LearningStore::GetJob(int64_t id, Deadline deadline) {
  v1::Job job;
  ROAR_RETURN_IF_ERROR(
      impl_->admin.Run("reading a training job", deadline, [&](pqxx::work& tx) -> absl::Status {
        pqxx::result r = tx.exec_params(std::string(kJobColumns) + "WHERE id = $1", id);
        if (r.empty()) return absl::NotFoundError(absl::StrCat("training job ", id, " not found"));
        job = JobOf(r[0]);
        return absl::OkStatus();
      }));
  return job;
}

absl::StatusOr<v1::ListJobsResponse> LearningStore::ListJobs(uint32_t limit, Deadline deadline) {
  v1::ListJobsResponse resp;
  ROAR_RETURN_IF_ERROR(impl_->admin.Run("listing training jobs", deadline, [&](pqxx::work& tx) {
    for (const auto& r : tx.exec_params(std::string(kJobColumns) + "ORDER BY id DESC LIMIT $1",
                                        static_cast<int64_t>(limit == 0 ? 50 : limit))) {
      *resp.add_jobs() = JobOf(r);
    }
    return absl::OkStatus();
  }));
  return resp;
}

absl::StatusOr<bool> LearningStore::CancelQueuedJob(int64_t id, const std::string& reason,
                                                    Deadline deadline) {
  bool cancelled = false;
  ROAR_RETURN_IF_ERROR(impl_->admin.Run("cancelling a training job", deadline, [&](pqxx::work& tx) {
    cancelled = !tx.exec_params(
                       "UPDATE roar.training_jobs SET state = 'cancelled', error = $2::text, "
                       "finished_at = now(), log = log || $2 WHERE id = $1 AND state = 'queued' "
                       "RETURNING id",
                       id, reason)
                     .empty();
    return absl::OkStatus();
  }));
  return cancelled;
}

absl::Status LearningStore::CancelQueuedJobsOfThisServer(const std::string& reason) {
  return impl_->admin.Run("cancelling queued training jobs", std::nullopt, [&](pqxx::work& tx) {
    tx.exec_params(
        "UPDATE roar.training_jobs SET state = 'cancelled', error = $2::text, finished_at = now(), "
        "log = log || $2 WHERE server_instance = $1 AND state = 'queued'",
        impl_->instance, reason);
    return absl::OkStatus();
  });
}

absl::StatusOr<bool> LearningStore::BeginJob(int64_t id) {
  bool begun = false;
  ROAR_RETURN_IF_ERROR(impl_->training.Run("starting a training job", std::nullopt,
                                           [&](pqxx::work& tx) {
                                             begun = !tx.exec_params(
                                                            "UPDATE roar.training_jobs SET state = "
                                                            "'running', started_at = now() "
                                                            "WHERE id = $1 AND state = 'queued' "
                                                            "RETURNING id",
                                                            id)
                                                          .empty();
                                             return absl::OkStatus();
                                           }));
  return begun;
}

absl::Status LearningStore::UpdateJob(int64_t id, double progress,
                                      const std::vector<std::string>& log) {
  return impl_->training.Run("recording training progress", std::nullopt, [&](pqxx::work& tx) {
    tx.exec_params(
        "UPDATE roar.training_jobs SET progress = $2, "
        "log = ARRAY(SELECT jsonb_array_elements_text($3::jsonb)) WHERE id = $1",
        id, std::clamp(progress, 0.0, 1.0), LogJson(log));
    return absl::OkStatus();
  });
}

absl::Status LearningStore::EndJob(int64_t id, const std::string& state, const std::string& error,
                                   const std::vector<std::string>& log) {
  return impl_->training.Run("finishing a training job", std::nullopt, [&](pqxx::work& tx) {
    tx.exec_params(
        "UPDATE roar.training_jobs SET state = $2, error = nullif($3, ''), finished_at = now(), "
        "progress = CASE WHEN $2 = 'skipped' THEN 1 ELSE progress END, "
        "log = ARRAY(SELECT jsonb_array_elements_text($4::jsonb)) WHERE id = $1",
        id, state, error, LogJson(log));
    return absl::OkStatus();
  });
}

absl::StatusOr<TrainingData> LearningStore::LoadTrainingData() {
  TrainingData data;
  using Snapshot = pqxx::transaction<pqxx::repeatable_read, pqxx::read_only>;
  ROAR_RETURN_IF_ERROR(impl_->training.Run<Snapshot>(
      "reading the training data", std::nullopt, [&](Snapshot& tx) {
        pqxx::result facts =
            tx.exec("SELECT object, action, role, score, least(total_weight, 4) FROM roar.facts");
        data.facts.reserve(facts.size());
        for (const auto& r : facts) {
          data.facts.push_back(TrainingFact{r[0].as<std::string>(), r[1].as<std::string>(),
                                            r[2].as<std::string>(), r[3].as<double>(),
                                            r[4].as<double>()});
        }
        for (const auto& r : tx.exec("SELECT object, feature, value FROM roar.object_features")) {
          data.features.push_back(
              TrainingFeature{r[0].as<std::string>(), r[1].as<std::string>(), r[2].as<double>()});
        }
        for (const auto& r :
             tx.exec("SELECT site, count(*), max(id) FROM roar.observations GROUP BY site")) {
          data.observations += r[1].as<int64_t>();
          data.newest_ids[r[0].as<std::string>()] = r[2].as<int64_t>();
        }
        return absl::OkStatus();
      }));
  return data;
}

absl::StatusOr<StoredModel> LearningStore::StoreModel(
    int64_t job_id, const ModelRecord& model, const std::vector<CellPrediction>& predictions,
    const PromotionRule& rule, size_t keep, std::stop_token stop, std::vector<std::string> log,
    const std::function<std::string(const StoredModel&)>& outcome) {
  StoredModel stored;
  ROAR_RETURN_IF_ERROR(impl_->training.Run(
      "storing the model", std::nullopt, [&](pqxx::work& tx) -> absl::Status {
        // Locks the active row: a concurrent promotion decides after this one.
        ActiveModel active;
        pqxx::result a =
            tx.exec("SELECT version, metrics::text FROM roar.models WHERE active FOR UPDATE");
        if (!a.empty()) {
          active.version = a[0][0].as<int64_t>();
          ParseNumberMap(a[0][1].as<std::string>(), &active.metrics);
        }
        stored.promotion = rule(active);
        stored.version =
            tx.exec_params1(
                  "INSERT INTO roar.models (learner, parameters, training_size, data_snapshot, "
                  "metrics, status, reason, prediction_count, calibration) "
                  "VALUES ($1, $2::jsonb, $3, $4::jsonb, $5::jsonb, $6, $7, $8, "
                  "coalesce(nullif($9, '')::jsonb, '{}')) RETURNING version",
                  model.learner, Json(model.parameters).dump(),
                  static_cast<int64_t>(model.training_size), model.data_snapshot,
                  Json(model.metrics).dump(), stored.promotion.promote ? "promoted" : "rejected",
                  stored.promotion.reason, static_cast<int64_t>(predictions.size()),
                  model.reliability_json)[0]
                .as<int64_t>();
        {
          pqxx::stream_to copy(tx, "roar.predictions",
                               std::vector<std::string>{"model_version", "object", "action", "role",
                                                        "score", "confidence"});
          size_t n = 0;
          for (const auto& p : predictions) {
            if (++n % 4096 == 0 && stop.stop_requested()) break;
            copy << std::make_tuple(stored.version, p.object, p.action, p.role, p.score,
                                    p.confidence);
          }
          copy.complete();
        }
        if (stored.promotion.promote) tx.exec_params("SELECT roar.activate_model($1)", stored.version);
        stored.pruned = static_cast<int64_t>(tx.exec_params(kPrune, static_cast<int64_t>(keep)).size());
        log.push_back(outcome(stored));
        tx.exec_params(
            "UPDATE roar.training_jobs SET state = 'succeeded', progress = 1, model_version = $2, "
            "finished_at = now(), log = ARRAY(SELECT jsonb_array_elements_text($3::jsonb)) "
            "WHERE id = $1",
            job_id, stored.version, LogJson(log));
        // The last moment a cancel can still undo everything.
        if (stop.stop_requested()) return absl::CancelledError("training job cancelled");
        return absl::OkStatus();
      }));
  return stored;
}

absl::StatusOr<v1::ListModelsResponse> LearningStore::ListModels(uint32_t limit,
                                                                 Deadline deadline) {
  v1::ListModelsResponse resp;
  ROAR_RETURN_IF_ERROR(impl_->admin.Run("listing models", deadline, [&](pqxx::work& tx) {
    for (const auto& r :
         tx.exec_params(std::string(kModelColumns) + "ORDER BY version DESC LIMIT $1",
                        limit == 0 ? std::numeric_limits<int64_t>::max() : int64_t{limit})) {
      *resp.add_models() = ModelOf(r);
    }
    return absl::OkStatus();
  }));
  return resp;
}

absl::StatusOr<v1::Model> LearningStore::Activate(int64_t version, Deadline deadline) {
  v1::Model model;
  ROAR_RETURN_IF_ERROR(
      impl_->admin.Run("activating a model", deadline, [&](pqxx::work& tx) -> absl::Status {
        ROAR_ASSIGN_OR_RETURN(v1::Model before, ModelRow(tx, version));
        if (before.predictions_pruned()) {
          return absl::FailedPreconditionError(
              absl::StrCat("the predictions of model ", version,
                           " were pruned (--model-retention); train a new model"));
        }
        tx.exec_params("SELECT roar.activate_model($1)", version);
        ROAR_ASSIGN_OR_RETURN(model, ModelRow(tx, version));
        return absl::OkStatus();
      }));
  return model;
}

absl::StatusOr<v1::Model> LearningStore::Rollback(Deadline deadline) {
  v1::Model model;
  ROAR_RETURN_IF_ERROR(
      impl_->admin.Run("rolling back the model", deadline, [&](pqxx::work& tx) -> absl::Status {
        int64_t version = tx.exec1("SELECT roar.rollback_model()")[0].as<int64_t>();
        ROAR_ASSIGN_OR_RETURN(model, ModelRow(tx, version));
        return absl::OkStatus();
      }));
  return model;
}

}  // namespace roar::server
