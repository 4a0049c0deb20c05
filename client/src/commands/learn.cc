// `roar learn train|jobs|cancel|models|reliability|activate|rollback`: background learning
// and models.
#include <chrono>
#include <ctime>
#include <iostream>
#include <map>
#include <optional>
#include <thread>
#include <tuple>
#include <type_traits>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"
#include "roar/common/reliability_plot.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

// A protobuf timestamp as "YYYY-MM-DD HH:MM:SS" (UTC), "-" when unset.
std::string TimeText(const google::protobuf::Timestamp& ts) {
  if (ts.seconds() == 0 && ts.nanos() == 0) return "-";
  time_t t = static_cast<time_t>(ts.seconds());
  tm parts{};
  gmtime_r(&t, &parts);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &parts);
  return buf;
}

const char* JobStateName(v1::JobState s) {
  switch (s) {
    case v1::JOB_STATE_QUEUED:
      return "queued";
    case v1::JOB_STATE_RUNNING:
      return "running";
    case v1::JOB_STATE_SUCCEEDED:
      return "succeeded";
    case v1::JOB_STATE_FAILED:
      return "failed";
    case v1::JOB_STATE_CANCELLED:
      return "cancelled";
    case v1::JOB_STATE_SKIPPED:
      return "skipped";
    default:
      return "?";
  }
}

bool Finished(v1::JobState s) {
  return s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED ||
         s == v1::JOB_STATE_CANCELLED || s == v1::JOB_STATE_SKIPPED;
}

// "k=v, ..." sorted by key.
template <typename Map>
std::string Pairs(const Map& map, int decimals = -1) {
  std::map<std::string, std::string> sorted;
  for (const auto& [k, v] : map) {
    if constexpr (std::is_arithmetic_v<std::decay_t<decltype(v)>>) {
      sorted[k] = decimals < 0 ? absl::StrCat(v) : Fixed(v, decimals);
    } else {
      sorted[k] = v;
    }
  }
  std::vector<std::string> parts;
  for (const auto& [k, v] : sorted) parts.push_back(absl::StrCat(k, "=", v));
  return parts.empty() ? "-" : absl::StrJoin(parts, ", ");
}

// A model's held-out figures next to the base rate's: "AUC 0.91 (base 0.74),
// log-loss 0.052 (base 0.081), Brier 0.013 (base 0.016), ECE 0.004 (base 0.006)".
std::string HeldOutText(const v1::Model& m) {
  const auto& metrics = m.metrics();
  auto get = [&](const char* name) -> std::optional<double> {
    auto it = metrics.find(name);
    if (it == metrics.end()) return std::nullopt;
    return it->second;
  };
  std::vector<std::string> parts;
  for (auto [label, name, base] :
       {std::tuple{"AUC", "held_out_auc", "base_auc"},
        std::tuple{"log-loss", "log_loss", "base_log_loss"},
        std::tuple{"Brier", "brier", "base_brier"}, std::tuple{"ECE", "ece", "base_ece"}}) {
    auto v = get(name);
    if (!v) continue;
    auto b = get(base);
    parts.push_back(absl::StrCat(label, " ", Fixed(*v, 4),
                                 b ? absl::StrCat(" (base ", Fixed(*b, 4), ")") : ""));
  }
  if (auto n = get("held_out_positives")) {
    parts.push_back(absl::StrCat(
        "on ", Fixed(*n, 0), " holding + ", Fixed(get("held_out_known_negatives").value_or(0), 0),
        " negative + ", Fixed(get("held_out_unobserved").value_or(0), 0), " unobserved cells"));
  }
  return parts.empty() ? Pairs(metrics, 4) : absl::StrJoin(parts, ", ");
}

// The reliability bins of a model as a plot series.
roar::common::ReliabilitySeries SeriesOf(
    const std::string& label, const google::protobuf::RepeatedPtrField<v1::ReliabilityBin>& bins,
    double ece) {
  roar::common::ReliabilitySeries s;
  s.label = label;
  s.ece = ece;
  for (const auto& b : bins) {
    s.bins.push_back(roar::common::ReliabilityBin{b.lower(), b.upper(), b.mean_predicted(),
                                                  b.observed_rate(), b.weight(), b.count()});
  }
  return s;
}

void PrintJob(const v1::Job& j) {
  std::cout << "job " << j.id() << ": " << j.learner() << " (" << j.trigger() << "), "
            << JobStateName(j.state()) << ", " << static_cast<int>(j.progress() * 100 + 0.5)
            << "%\n";
  if (!j.parameters().empty()) std::cout << "  parameters: " << Pairs(j.parameters()) << "\n";
  std::cout << "  created " << TimeText(j.created_at()) << ", started " << TimeText(j.started_at())
            << ", finished " << TimeText(j.finished_at()) << "\n";
  if (j.model_version() != 0) std::cout << "  model " << j.model_version() << "\n";
  if (!j.error().empty()) std::cout << "  error: " << j.error() << "\n";
  for (const auto& line : j.log()) std::cout << "  | " << line << "\n";
}

int RunLearn(Args args) {
  Global g;
  std::vector<std::string> rest, params;
  std::string learner;
  bool wait = false;
  int limit = 0;
  ArgParser p("roar learn",
              "train [--learner ha|mmr] [--param K=V,...] [--wait] | jobs [JOB] | cancel JOB |\n"
              "       models | reliability VERSION [--plot FILE.png] | activate VERSION | rollback",
              "Background learning. `train` starts a training job (its id is printed; --wait\n"
              "follows it to the end); `jobs` lists jobs with state and progress (one JOB: its\n"
              "log); `models` lists the models, the active one marked, with parameters,\n"
              "training size and held-out calibration (AUC, log-loss, Brier score, ECE, each\n"
              "next to the per-column base rate's); `reliability` shows a model's reliability\n"
              "diagram (--plot draws it as a PNG); `activate` makes a model active; `rollback`\n"
              "re-activates the model active before the current one. A job with too little\n"
              "evidence to judge a model ends `skipped`, with the reason.");
  AddGlobal(p, g);
  std::string plot;
  p.Rest("ARGS", &rest,
         "train, jobs [JOB], cancel JOB, models, reliability VERSION, activate VERSION or "
         "rollback")
      .Option("learner", &learner, "NAME", "train: ha or mmr (default: the server's first)")
      .Option("param", &params, "K=V,...", "train: learner parameters")
      .Flag("wait", &wait,
            "train: wait for the job to end; exit 1 if it failed or was cancelled (a skipped "
            "job, too little evidence, exits 0)")
      .Option("plot", &plot, "FILE.png", "reliability: draw the diagram into FILE.png")
      .Option("limit", &limit, "N", "jobs, models: at most N (0: the server's default)");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  if (limit < 0) return Usage(absl::InvalidArgumentError("--limit must be >= 0"));
  auto client = MakeClient(g);
  const std::string verb = rest.empty() ? "" : rest[0];
  auto usage = [&](const char* text) { return Usage(absl::InvalidArgumentError(text)); };
  if (verb == "train") {
    if (rest.size() != 1) return usage("usage: roar learn train [--learner NAME] [--wait]");
    v1::StartTrainingRequest req;
    req.set_learner(learner);
    for (const auto& kv : params) {
      auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) {
        return Usage(
            absl::InvalidArgumentError(absl::StrCat("--param '", kv, "' is not KEY=VALUE")));
      }
      (*req.mutable_parameters())[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    auto started = client.StartTraining(req);
    if (!started.ok()) return Fail(started.status());
    if (!wait) {
      if (g.json) {
        std::cout << roar::cli::ToJson(*started) << "\n";
      } else {
        std::cout << "job " << started->job_id() << " queued\n";
      }
      return roar::cli::kExitOk;
    }
    // Follows the job: its new log lines on stderr, the outcome on stdout.
    int shown = 0;
    absl::StatusOr<v1::Job> job;
    while (true) {
      job = client.GetJob(started->job_id());
      if (!job.ok()) return Fail(job.status());
      for (; shown < job->log_size(); ++shown) {
        std::cerr << "job " << job->id() << ": " << job->log(shown) << "\n";
      }
      if (Finished(job->state())) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    if (g.json) {
      std::cout << roar::cli::ToJson(*job) << "\n";
    } else {
      std::cout << "job " << job->id() << " " << JobStateName(job->state());
      if (job->model_version() != 0) std::cout << ": model " << job->model_version();
      if (!job->error().empty()) std::cout << ": " << job->error();
      std::cout << "\n";
    }
    return job->state() == v1::JOB_STATE_SUCCEEDED || job->state() == v1::JOB_STATE_SKIPPED
               ? roar::cli::kExitOk
               : roar::cli::kExitFailure;
  }
  if (verb == "jobs" && rest.size() == 2) {
    auto job = client.GetJob(rest[1]);
    if (!job.ok()) return Fail(job.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*job) << "\n";
    } else {
      PrintJob(*job);
    }
    return roar::cli::kExitOk;
  }
  if (verb == "jobs" && rest.size() == 1) {
    auto jobs = client.ListJobs(static_cast<uint32_t>(limit));
    if (!jobs.ok()) return Fail(jobs.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*jobs) << "\n";
      return roar::cli::kExitOk;
    }
    Table t({"job", "learner", "trigger", "state", "progress", "model", "created", "last"});
    for (const auto& j : jobs->jobs()) {
      std::string last = !j.error().empty() ? j.error() : j.log().empty() ? "" : *j.log().rbegin();
      t.Add({j.id(), j.learner(), j.trigger(), JobStateName(j.state()),
             absl::StrCat(static_cast<int>(j.progress() * 100 + 0.5), "%"),
             j.model_version() == 0 ? "-" : std::to_string(j.model_version()),
             TimeText(j.created_at()), last});
    }
    std::cout << jobs->jobs_size() << " job" << (jobs->jobs_size() == 1 ? "" : "s") << "\n";
    if (!t.empty()) std::cout << t.Render();
    return roar::cli::kExitOk;
  }
  if (verb == "cancel") {
    if (rest.size() != 2) return usage("usage: roar learn cancel JOB");
    auto job = client.CancelJob(rest[1]);
    if (!job.ok()) return Fail(job.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*job) << "\n";
    } else {
      std::cout << "job " << job->id() << " " << JobStateName(job->state()) << "\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb == "models") {
    if (rest.size() != 1) return usage("usage: roar learn models [--limit N]");
    auto models = client.ListModels(static_cast<uint32_t>(limit));
    if (!models.ok()) return Fail(models.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*models) << "\n";
      return roar::cli::kExitOk;
    }
    Table t({"version", "learner", "active", "status", "trained", "cells", "predictions",
             "held-out", "parameters", "reason"});
    for (const auto& m : models->models()) {
      t.Add({std::to_string(m.version()), m.learner(), m.active() ? "active" : "", m.status(),
             TimeText(m.trained_at()), std::to_string(m.training_size()),
             m.predictions_pruned() ? "pruned" : std::to_string(m.prediction_count()),
             HeldOutText(m), Pairs(m.parameters()), m.reason()});
    }
    std::cout << models->models_size() << " model" << (models->models_size() == 1 ? "" : "s")
              << "\n";
    if (!t.empty()) std::cout << t.Render();
    return roar::cli::kExitOk;
  }
  if (verb == "reliability") {
    int64_t version = 0;
    if (rest.size() != 2 || !absl::SimpleAtoi(rest[1], &version) || version <= 0) {
      return usage("usage: roar learn reliability VERSION [--plot FILE.png]");
    }
    auto models = client.ListModels(0);
    if (!models.ok()) return Fail(models.status());
    const v1::Model* model = nullptr;
    for (const auto& m : models->models()) {
      if (m.version() == version) model = &m;
    }
    if (model == nullptr) {
      return Fail(absl::NotFoundError(absl::StrCat("model ", version, " does not exist")));
    }
    if (model->reliability().empty()) {
      return Fail(absl::FailedPreconditionError(absl::StrCat(
          "model ", version, " has no reliability diagram (it was trained before calibration)")));
    }
    auto metric = [&](const char* name) {
      auto it = model->metrics().find(name);
      return it == model->metrics().end() ? 0.0 : it->second;
    };
    if (!plot.empty()) {
      roar::common::ReliabilityPlot diagram;
      diagram.title = absl::StrCat("model ", version, " (", model->learner(), "), held-out cells");
      diagram.series.push_back(
          SeriesOf(absl::StrCat("model ", version), model->reliability(), metric("ece")));
      diagram.series.push_back(
          SeriesOf("base rate", model->base_rate_reliability(), metric("base_ece")));
      if (absl::Status s = roar::common::WriteReliabilityPng(diagram, plot); !s.ok()) {
        return Fail(s);
      }
    }
    if (g.json) {
      std::cout << roar::cli::ToJson(*model) << "\n";
      return roar::cli::kExitOk;
    }
    std::cout << "model " << version << " (" << model->learner() << "): " << HeldOutText(*model)
              << "\n";
    Table t({"bin", "cells", "weight", "mean predicted", "observed"});
    for (const auto& b : model->reliability()) {
      t.Add({absl::StrCat("[", Fixed(b.lower(), 1), ", ", Fixed(b.upper(), 1), ")"),
             std::to_string(b.count()), Fixed(b.weight(), 1),
             b.weight() > 0 ? Fixed(b.mean_predicted(), 4) : "-",
             b.weight() > 0 ? Fixed(b.observed_rate(), 4) : "-"});
    }
    std::cout << t.Render();
    if (!plot.empty()) std::cout << "wrote " << plot << "\n";
    return roar::cli::kExitOk;
  }
  if (verb == "activate" || verb == "rollback") {
    absl::StatusOr<v1::Model> model;
    if (verb == "activate") {
      int64_t version = 0;
      if (rest.size() != 2 || !absl::SimpleAtoi(rest[1], &version) || version <= 0) {
        return usage("usage: roar learn activate VERSION (a model version > 0)");
      }
      model = client.ActivateModel(version);
    } else {
      if (rest.size() != 1) return usage("usage: roar learn rollback");
      model = client.RollbackModel();
    }
    if (!model.ok()) return Fail(model.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*model) << "\n";
    } else {
      std::cout << "model " << model->version() << " (" << model->learner() << ") is active\n";
    }
    return roar::cli::kExitOk;
  }
  return usage(
      "usage: roar learn train [--learner NAME] [--wait] | jobs [JOB] | cancel JOB | models | "
      "reliability VERSION [--plot FILE.png] | activate VERSION | rollback");
}

const CommandRegistrar kLearn("learn", "learning and models", &RunLearn,
                              "train|jobs|cancel|models|reliability|activate|rollback");

}  // namespace
}  // namespace roar::cli
