// Background learning on a real server and embedded PostgreSQL: observations
// in, a training job, a promoted model served as inferred affordances while
// robots keep querying; rejection of worse models, rollback, cancellation,
// the schedule, learners off, restarts in the middle of a training, and
// training workers that crash, hang past the time limit or are cancelled.
#include <sched.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <pqxx/pqxx>
#include <random>
#include <thread>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "learning/learning.h"
#include "learning_helpers.h"

namespace roar::server {
namespace {
using roar::testing::ActiveVersion;
using roar::testing::EndlessMmr;
using roar::testing::FreshDatabase;
using roar::testing::InferredOf;
using roar::testing::LearningServerOptions;
using roar::testing::ModelOf;
using roar::testing::ObserveCells;
using roar::testing::PlantedAffordances;
using roar::testing::Psql;
using roar::testing::ServerProcess;
using roar::testing::StartServerWith;
using roar::testing::TestCell;
using roar::testing::ThorAffordances;
using roar::testing::Train;
using roar::testing::TestThread;
using roar::testing::WaitFor;
using roar::testing::WaitForJob;
using Clock = std::chrono::steady_clock;

std::set<std::string> ObjectsOf(const std::vector<TestCell>& cells) {
  std::set<std::string> out;
  for (const auto& c : cells) out.insert(c.object);
  return out;
}

// Whether every inferred cell the server serves for `objects` comes from
// model `version` (and there is at least one).
bool Serves(Client& client, const std::set<std::string>& objects, int64_t version) {
  auto inferred = InferredOf(client, objects);
  if (inferred.empty()) return false;
  for (const auto& [cell, value] : inferred) {
    if (value.second != version) return false;
  }
  return true;
}

// Waits until a job runs.
bool Running(Client& client, const std::string& id) {
  return WaitFor(
      [&] {
        auto j = client.GetJob(id);
        return j.ok() && j->state() == v1::JOB_STATE_RUNNING;
      },
      std::chrono::seconds(20));
}

TEST(Learning, APromotedModelIsServedAsInferredWhileQueriesRunWithoutStalls) {
  std::string db = FreshDatabase();
  auto server = StartServerWith(LearningServerOptions(db, {"ha"}));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> observed;
  std::set<TestCell> hidden;
  PlantedAffordances(2000, 0.7, &observed, &hidden);
  ROAR_ASSERT_OK(ObserveCells(client, observed));

  // WatchAffordances must announce the promotion.
  auto stream = client.Watch(v1::WatchAffordancesRequest());
  std::atomic<int64_t> announced{0};
  TestThread watcher(
      [&] {
        v1::AffordanceChange change;
        while (stream->Next(&change)) {
          if (change.kind() == v1::CHANGE_KIND_MODEL) announced = change.model_version();
        }
      },
      [&] { stream->Cancel(); });

  // A robot's query loop for the whole job: every call's latency.
  std::atomic<bool> stop{false};
  std::vector<double> latency_ms;
  int errors = 0;
  TestThread robot(
      [&] {
        Client reader(ClientOptions{.address = server->address()});
        uint64_t i = 0;
        while (!stop) {
          auto t0 = Clock::now();
          auto r = reader.GetAffordances("thing" + std::to_string((i++ * 7919) % 2000));
          latency_ms.push_back(
              std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          if (!r.ok()) ++errors;
        }
      },
      [&] { stop = true; });

  auto job = Train(client, "ha");
  ROAR_ASSERT_OK(job);
  ASSERT_EQ(job->state(), v1::JOB_STATE_SUCCEEDED) << job->error();
  ASSERT_GT(job->model_version(), 0);
  const int64_t version = job->model_version();
  std::set<std::string> some;
  for (int o = 0; o < 200; ++o) some.insert("thing" + std::to_string(o));
  ASSERT_TRUE(WaitFor([&] { return Serves(client, some, version); }, std::chrono::seconds(60)));
  ASSERT_TRUE(WaitFor([&] { return announced == version; }, std::chrono::seconds(30)));
  robot.Join();
  watcher.Join();

  v1::Model model = ModelOf(client, version);
  EXPECT_TRUE(model.active());
  EXPECT_EQ(model.status(), "promoted");
  EXPECT_EQ(model.learner(), "ha");
  EXPECT_EQ(model.training_size(), observed.size());
  EXPECT_GT(model.prediction_count(), 0u);
  EXPECT_TRUE(model.metrics().contains("held_out_auc"));
  EXPECT_FALSE(model.parameters().empty()) << "the fitted parameters, defaults filled in";
  // jsonb's text form: `"key": value`.
  EXPECT_NE(model.data_snapshot().find("\"observations\": " + std::to_string(observed.size())),
            std::string::npos)
      << model.data_snapshot();
  EXPECT_GE(job->log_size(), 5) << "phases are logged";

  // The inferred cells are mostly the planted cells nobody observed.
  auto inferred = InferredOf(client, some);
  size_t true_ones = 0;
  for (const auto& [cell, value] : inferred) {
    auto [object, action, role] = cell;
    true_ones += hidden.count(TestCell{object, action, role});
  }
  EXPECT_GE(true_ones, inferred.size() * 7 / 10) << true_ones << " of " << inferred.size();

  // The other reads serve them with provenance too.
  const auto& [object, action, role] = inferred.begin()->first;
  v1::ScoreRelationsRequest score;
  auto* cell = score.add_cells();
  cell->set_object(object);
  cell->set_action(action);
  cell->set_role(role);
  auto scored = client.ScoreRelations(score);
  ROAR_ASSERT_OK(scored);
  EXPECT_EQ(scored->scores(0).provenance(), v1::PROVENANCE_INFERRED);
  EXPECT_EQ(scored->scores(0).model_version(), version);
  EXPECT_GT(scored->scores(0).confidence(), 0);
  // FindSubstitutes counts the inferred cell once a predicate names it.
  v1::DefinePredicateRequest define;
  define.mutable_predicate()->set_name("plantedPredicate");
  define.mutable_predicate()->set_action(action);
  define.mutable_predicate()->set_role(role);
  ROAR_ASSERT_OK(client.DefinePredicate(define));
  v1::FindSubstitutesRequest subst;
  subst.set_missing_object("somethingAbsent");
  subst.add_required_predicates("plantedPredicate");
  subst.add_scene_objects(object);
  absl::StatusOr<v1::FindSubstitutesResponse> found;
  ASSERT_TRUE(WaitFor([&] {
    found = client.FindSubstitutes(subst);
    return found.ok() && found->substitutes_size() == 1;
  })) << (found.ok() ? found->DebugString() : found.status().ToString());
  EXPECT_EQ(found->substitutes(0).object(), object);
  EXPECT_EQ(found->substitutes(0).evidence(0).provenance(), v1::PROVENANCE_INFERRED);
  EXPECT_EQ(found->substitutes(0).evidence(0).model_version(), version);
  subst.set_include_inferred(false);
  auto known_only = client.FindSubstitutes(subst);
  ROAR_ASSERT_OK(known_only);
  EXPECT_EQ(known_only->substitutes_size(), 0);

  // Serving never waited for the training: no call failed. Latency is
  // reported, not asserted (tests never assert timings; the benchmark
  // roar-bench-learning measures it against a baseline).
  ASSERT_FALSE(latency_ms.empty());
  std::sort(latency_ms.begin(), latency_ms.end());
  double p99 = latency_ms[latency_ms.size() * 99 / 100];
  size_t stalls = static_cast<size_t>(
      latency_ms.end() - std::upper_bound(latency_ms.begin(), latency_ms.end(), 50.0));
  EXPECT_EQ(errors, 0);
  std::cout << "query loop during training: " << latency_ms.size() << " calls, p99 " << p99
            << " ms, worst " << latency_ms.back() << " ms, " << stalls << " over 50 ms\n";
}

TEST(Learning, AWorseModelIsNotPromotedAndRollbackRestoresTheEarlierAnswers) {
  std::string db = FreshDatabase();
  auto server = StartServerWith(LearningServerOptions(db, {"ha"}));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  ROAR_ASSERT_OK(ObserveCells(client, imported));
  const auto objects = ObjectsOf(imported);

  auto first = Train(client, "ha");
  ROAR_ASSERT_OK(first);
  ASSERT_EQ(first->state(), v1::JOB_STATE_SUCCEEDED) << first->error();
  const int64_t v1 = first->model_version();
  const std::string reason = ModelOf(client, v1).reason();
  EXPECT_NE(reason.find("of the base rate (skill "), std::string::npos) << reason;
  EXPECT_NE(reason.find("; no model was active"), std::string::npos) << reason;
  ASSERT_TRUE(WaitFor([&] { return Serves(client, objects, v1); }));
  const auto answers = InferredOf(client, objects);

  // One dimension cannot tell THOR's objects apart: worse than the base rate.
  auto worse = Train(client, "ha", {{"dims", "1"}});
  ROAR_ASSERT_OK(worse);
  ASSERT_EQ(worse->state(), v1::JOB_STATE_SUCCEEDED) << worse->error();
  const int64_t v2 = worse->model_version();
  v1::Model rejected = ModelOf(client, v2);
  EXPECT_EQ(rejected.status(), "rejected");
  EXPECT_FALSE(rejected.active());
  EXPECT_NE(rejected.reason().find("base rate"), std::string::npos) << rejected.reason();
  EXPECT_EQ(ActiveVersion(client), v1);
  EXPECT_EQ(InferredOf(client, objects), answers);

  // An administrator activates it anyway (it predicts less), then rolls back.
  auto activated = client.ActivateModel(v2);
  ROAR_ASSERT_OK(activated);
  EXPECT_TRUE(activated->active());
  ASSERT_TRUE(WaitFor([&] { return InferredOf(client, objects) != answers; }));
  auto rolled = client.RollbackModel();
  ROAR_ASSERT_OK(rolled);
  EXPECT_EQ(rolled->version(), v1);
  ASSERT_TRUE(WaitFor([&] { return Serves(client, objects, v1); }));
  EXPECT_EQ(InferredOf(client, objects), answers);
  EXPECT_EQ(ModelOf(client, v2).status(), "retired");
  // Nothing earlier than model 1.
  EXPECT_EQ(client.RollbackModel().status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(client.ActivateModel(999).status().code(), absl::StatusCode::kNotFound);
}

// The gate on metrics alone: each comparison can refuse.
TEST(Promotion, AModelMustBeatTheBaseRateAndNotHaveLessSkillThanTheActiveModel) {
  std::map<std::string, double> good = {{"log_loss", 0.05}, {"held_out_auc", 0.90},
                                        {"base_log_loss", 0.08}, {"base_auc", 0.70}};
  Promotion first = DecidePromotion(good, ActiveModel{});
  EXPECT_TRUE(first.promote) << first.reason;
  EXPECT_NE(first.reason.find("no model was active"), std::string::npos) << first.reason;
  auto worse_ll = good;
  worse_ll["log_loss"] = 0.09;
  Promotion p = DecidePromotion(worse_ll, ActiveModel{});
  EXPECT_FALSE(p.promote) << "no active model does not excuse losing to the base rate";
  EXPECT_NE(p.reason.find("not better than the base rate"), std::string::npos) << p.reason;
  auto worse_auc = good;
  worse_auc["held_out_auc"] = 0.70;
  EXPECT_FALSE(DecidePromotion(worse_auc, ActiveModel{}).promote) << "a tie is not a win";
  // Against the active model: skill over each one's own base rate (good:
  // log-loss skill 1 - 0.05/0.08 = 0.375, AUC skill +0.20).
  ActiveModel active{.version = 4,
                     .metrics = {{"log_loss", 0.04}, {"base_log_loss", 0.08},
                                 {"held_out_auc", 0.85}, {"base_auc", 0.70}}};
  Promotion vs_active = DecidePromotion(good, active);
  EXPECT_FALSE(vs_active.promote);
  EXPECT_NE(vs_active.reason.find("log-loss skill 0.375 below 0.500 of the active model 4"),
            std::string::npos)
      << vs_active.reason;
  active.metrics = {{"log_loss", 0.06}, {"base_log_loss", 0.08}, {"held_out_auc", 0.95},
                    {"base_auc", 0.70}};
  EXPECT_NE(DecidePromotion(good, active).reason.find("AUC skill +0.200 below +0.250"),
            std::string::npos)
      << DecidePromotion(good, active).reason;
  // The same skill on other held-out cells (more evidence, a lower base rate): a tie promotes.
  active.metrics = {{"log_loss", 0.025}, {"base_log_loss", 0.04}, {"held_out_auc", 0.80},
                    {"base_auc", 0.60}};
  EXPECT_TRUE(DecidePromotion(good, active).promote) << DecidePromotion(good, active).reason;
  active.metrics = {{"log_loss", 0.06}, {"base_log_loss", 0.08}, {"held_out_auc", 0.85},
                    {"base_auc", 0.70}};
  EXPECT_TRUE(DecidePromotion(good, active).promote);
  // A model stored before calibration has no figures to compare with.
  active.metrics = {{"held_out_auc", 0.99}};
  EXPECT_TRUE(DecidePromotion(good, active).promote);
  EXPECT_FALSE(DecidePromotion(std::map<std::string, double>{{"held_out_auc", 0.9}}, ActiveModel{})
                   .promote)
      << "without calibration figures nothing is promoted";
}

// Too little evidence: the job ends skipped with the reason, stores no model
// and leaves what is served as it was.
TEST(Learning, TooLittleEvidenceSkipsTheJobAndChangesNothing) {
  std::string db = FreshDatabase();
  auto server = StartServerWith(LearningServerOptions(db, {"ha"}));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> cells;
  for (int o = 0; o < 10; ++o) {
    cells.push_back({"fruit" + std::to_string(o), "cut", "null"});
    cells.push_back({"fruit" + std::to_string(o), "drop", "null"});
  }
  ROAR_ASSERT_OK(ObserveCells(client, cells));
  // A model activated by hand serves one prediction.
  auto psql = Psql(db,
                   "INSERT INTO roar.models(version, learner) VALUES (5, 'ha');"
                   "INSERT INTO roar.predictions VALUES (5, 'fruit0', 'pick place', 'null', 0.8, 0.6);"
                   "SELECT roar.activate_model(5);");
  ASSERT_EQ(psql.exit_code, 0) << psql.err;
  ASSERT_TRUE(WaitFor([&] { return Serves(client, {"fruit0"}, 5); }));
  const auto before = InferredOf(client, ObjectsOf(cells));
  for (const char* learner : {"ha", "mmr"}) {
    auto job = Train(client, learner);
    ROAR_ASSERT_OK(job);
    EXPECT_EQ(job->state(), v1::JOB_STATE_SKIPPED) << job->DebugString();
    EXPECT_EQ(job->model_version(), 0);
    EXPECT_NE(job->error().find("not enough evidence: 20 known cells (20 holding, 0 negatives)"),
              std::string::npos)
        << job->error();
    EXPECT_NE(job->error().find("at least 20 withheld cells that hold"), std::string::npos)
        << job->error();
  }
  auto models = client.ListModels();
  ROAR_ASSERT_OK(models);
  EXPECT_EQ(models->models_size(), 1) << "no model stored";
  EXPECT_EQ(ActiveVersion(client), 5);
  EXPECT_EQ(InferredOf(client, ObjectsOf(cells)), before);
  auto rows = Psql(db, "SELECT state FROM roar.training_jobs ORDER BY id");
  EXPECT_EQ(rows.out, "skipped\nskipped\n");
}

// A model no better than the base rate of its column is rejected even with
// no model active, and nothing is served: one dimension cannot tell THOR's
// objects apart, and ranks held-out cells worse than the column rates do.
TEST(Learning, AModelNoBetterThanTheBaseRateIsRejected) {
  std::string db = FreshDatabase();
  auto server = StartServerWith(LearningServerOptions(db, {"ha"}));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> cells, held_out;
  ThorAffordances(&cells, &held_out);
  ROAR_ASSERT_OK(ObserveCells(client, cells));
  auto job = Train(client, "ha", {{"dims", "1"}});
  ROAR_ASSERT_OK(job);
  ASSERT_EQ(job->state(), v1::JOB_STATE_SUCCEEDED) << job->DebugString();
  v1::Model model = ModelOf(client, job->model_version());
  EXPECT_EQ(model.status(), "rejected") << model.reason();
  EXPECT_FALSE(model.active());
  EXPECT_NE(model.reason().find("not better than the base rate per column"), std::string::npos)
      << model.reason();
  EXPECT_EQ(ActiveVersion(client), 0);
  EXPECT_TRUE(InferredOf(client, ObjectsOf(cells)).empty());
  // Its calibration is stored and reported all the same.
  for (const char* m : {"log_loss", "brier", "ece", "base_log_loss", "base_auc", "held_out_auc"}) {
    EXPECT_TRUE(model.metrics().contains(m)) << m;
  }
  EXPECT_EQ(model.reliability_size(), 10);
  EXPECT_EQ(model.base_rate_reliability_size(), 10);
}

TEST(Learning, ACancelledJobChangesNothing) {
  std::string db = FreshDatabase();
  auto server = StartServerWith(LearningServerOptions(db, {"ha"}));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  ROAR_ASSERT_OK(ObserveCells(client, imported));
  const auto objects = ObjectsOf(imported);
  auto first = Train(client, "ha");
  ROAR_ASSERT_OK(first);
  const int64_t active = first->model_version();
  ASSERT_TRUE(WaitFor([&] { return Serves(client, objects, active); }));
  const auto answers = InferredOf(client, objects);

  v1::StartTrainingRequest endless;
  endless.set_learner("mmr");
  for (const auto& [k, v] : EndlessMmr()) (*endless.mutable_parameters())[k] = v;
  auto running = client.StartTraining(endless);
  ROAR_ASSERT_OK(running);
  auto queued = client.StartTraining(endless);
  ROAR_ASSERT_OK(queued);
  ASSERT_TRUE(Running(client, running->job_id()));

  // Queued: it never starts.
  auto q = client.CancelJob(queued->job_id());
  ROAR_ASSERT_OK(q);
  EXPECT_EQ(q->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_FALSE(q->has_started_at());
  // Running: the fit stops (CancelJob waits for it).
  auto r = client.CancelJob(running->job_id());
  ROAR_ASSERT_OK(r);
  EXPECT_EQ(r->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(r->error(), "cancelled by request");
  EXPECT_EQ(r->model_version(), 0);
  // Cancelling again is harmless; a finished job cannot be cancelled.
  EXPECT_EQ(client.CancelJob(running->job_id())->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(client.CancelJob(first->id()).status().code(), absl::StatusCode::kFailedPrecondition);

  auto models = client.ListModels();
  ROAR_ASSERT_OK(models);
  EXPECT_EQ(models->models_size(), 1);
  EXPECT_EQ(ActiveVersion(client), active);
  EXPECT_EQ(InferredOf(client, objects), answers);
  // The training thread is free again.
  auto next = Train(client, "ha");
  ROAR_ASSERT_OK(next);
  EXPECT_EQ(next->state(), v1::JOB_STATE_SUCCEEDED) << next->error();
}

// Counts the held-out cells served as inferred by `version`.
size_t InferredHeldOut(Client& client, const std::vector<TestCell>& held_out, int64_t version) {
  v1::ScoreRelationsRequest req;
  for (const auto& c : held_out) {
    auto* cell = req.add_cells();
    cell->set_object(c.object);
    cell->set_action(c.action);
    cell->set_role(c.role);
  }
  auto r = client.ScoreRelations(req);
  if (!r.ok()) return 0;
  size_t n = 0;
  for (const auto& s : r->scores()) {
    n += s.provenance() == v1::PROVENANCE_INFERRED && s.model_version() == version &&
         s.confidence() > 0 && s.score() >= 0.5;
  }
  return n;
}

TEST(Learning, WithLearnersOnAnObjectLackingARelationGetsItInferred) {
  std::string db = FreshDatabase();
  // Retraining starts by itself after 100 new evidence notifications.
  auto server = StartServerWith(LearningServerOptions(db, {"ha"}, 100));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  ASSERT_GE(held_out.size(), 30u);
  // One transaction of ~100 objects: one job, after the whole import.
  ROAR_ASSERT_OK(ObserveCells(client, imported));

  int64_t version = 0;
  ASSERT_TRUE(WaitFor(
      [&] {
        auto jobs = client.ListJobs();
        if (!jobs.ok()) return false;
        for (const auto& j : jobs->jobs()) {
          if (j.state() == v1::JOB_STATE_RUNNING || j.state() == v1::JOB_STATE_QUEUED) {
            return false;
          }
        }
        version = ActiveVersion(client);
        return version > 0;
      },
      std::chrono::seconds(60)));
  auto jobs = client.ListJobs();
  ROAR_ASSERT_OK(jobs);
  ASSERT_GE(jobs->jobs_size(), 1);
  EXPECT_EQ(jobs->jobs(jobs->jobs_size() - 1).trigger(), "evidence");
  // Some held-out relations come back as inferred, with a confidence and the
  // model version; calibrated, the model serves few cells, and most of what
  // it serves for these objects is true.
  ASSERT_TRUE(WaitFor([&] { return InferredHeldOut(client, held_out, version) > 0; }));
  size_t found = InferredHeldOut(client, held_out, version);
  EXPECT_GE(found, 3u) << found << " of " << held_out.size();
  std::set<std::string> objects;
  for (const auto& c : held_out) objects.insert(c.object);
  const size_t served = InferredOf(client, objects).size();
  EXPECT_GE(found * 2, served) << found << " true of " << served << " inferred";
  // Below 0.5 the model's candidates are stored too (down to
  // --prediction-min-score), and listed only when a read asks for them.
  const double floor = server::ServerOptions{}.learning.prediction_min_score;
  size_t candidates = 0;
  for (const auto& o : objects) {
    v1::GetAffordancesRequest req;
    req.set_object(o);
    req.set_min_score(0);
    auto r = client.GetAffordances(req);
    if (absl::IsNotFound(r.status())) continue;
    ROAR_ASSERT_OK(r);
    for (const auto& a : r->affordances()) {
      if (a.provenance() != v1::PROVENANCE_INFERRED) continue;
      EXPECT_GE(a.score(), floor) << o << " " << a.predicate();
      candidates += a.score() < 0.5;
    }
  }
  EXPECT_GT(candidates, 0u) << "no candidate below 0.5 is stored";
  std::cout << "held-out THOR_U relations inferred: " << found << " of " << held_out.size()
            << "\n";
}

TEST(Learning, WithLearnersOffNothingIsInferred) {
  std::string db = FreshDatabase();
  auto server = StartServerWith(LearningServerOptions(db, {}, 100));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  ROAR_ASSERT_OK(ObserveCells(client, imported));
  v1::StartTrainingRequest req;
  req.set_learner("ha");
  EXPECT_EQ(client.StartTraining(req).status().code(), absl::StatusCode::kFailedPrecondition);
  std::this_thread::sleep_for(std::chrono::seconds(1));
  EXPECT_EQ(client.ListModels()->models_size(), 0);
  EXPECT_EQ(client.ListJobs()->jobs_size(), 0);
  EXPECT_EQ(InferredOf(client, ObjectsOf(imported)).size(), 0u);
  EXPECT_EQ(InferredHeldOut(client, held_out, 0), 0u);
}

TEST(Learning, RetrainingStartsAfterTimeWhenEvidenceArrived) {
  std::string db = FreshDatabase();
  auto options = LearningServerOptions(db, {"ha"});
  options.learning.retrain_after = std::chrono::seconds(1);
  auto server = StartServerWith(options);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  ROAR_ASSERT_OK(ObserveCells(client, imported));
  ASSERT_TRUE(WaitFor([&] { return ActiveVersion(client) > 0; }, std::chrono::seconds(30)));
  auto jobs = client.ListJobs();
  ROAR_ASSERT_OK(jobs);
  ASSERT_EQ(jobs->jobs_size(), 1) << "no new evidence since: no second job";
  EXPECT_EQ(jobs->jobs(0).trigger(), "schedule");
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(client.ListJobs()->jobs_size(), 1);
}

// The job's time stamp as the system clock.
std::chrono::system_clock::time_point WhenQueued(const v1::Job& job) {
  return std::chrono::system_clock::time_point(
      std::chrono::seconds(job.created_at().seconds()) +
      std::chrono::duration_cast<std::chrono::system_clock::duration>(
          std::chrono::nanoseconds(job.created_at().nanos())));
}

// A server learning with ha after 10 new evidence notifications, settling as given.
std::unique_ptr<Server> StartSettlingServer(std::chrono::milliseconds settle,
                                            std::chrono::milliseconds settle_max) {
  auto options = LearningServerOptions(FreshDatabase(), {"ha"}, /*retrain_after_observations=*/10);
  options.learning.retrain_settle = settle;
  options.learning.retrain_settle_max = settle_max;
  return StartServerWith(options);
}

// The jobs once there is one (none after a generous wait: an empty list).
absl::StatusOr<v1::ListJobsResponse> FirstJobs(Client& client) {
  WaitFor([&] {
    auto jobs = client.ListJobs();
    return jobs.ok() && jobs->jobs_size() > 0;
  }, std::chrono::seconds(60));
  return client.ListJobs();
}

// A burst of evidence (an import, a peer site catching up) is learned once it
// ends, not by one job per retrain_after_observations of it.
TEST(Learning, AnEvidenceTriggeredJobWaitsUntilTheEvidenceSettles) {
  auto server = StartSettlingServer(std::chrono::seconds(4), std::chrono::hours(1));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  // In several transactions, each above the count; the last one sent at
  // `last_sent`: its evidence arrives after it, and the job 4 s after that.
  const size_t parts = 4;
  std::chrono::system_clock::time_point last_sent;
  for (size_t p = 0; p < parts; ++p) {
    std::vector<TestCell> part(imported.begin() + p * imported.size() / parts,
                               imported.begin() + (p + 1) * imported.size() / parts);
    last_sent = std::chrono::system_clock::now();
    ROAR_ASSERT_OK(ObserveCells(client, part));
  }
  auto jobs = FirstJobs(client);
  ROAR_ASSERT_OK(jobs);
  ASSERT_EQ(jobs->jobs_size(), 1) << "one job for the whole burst";
  EXPECT_EQ(jobs->jobs(0).trigger(), "evidence");
  EXPECT_GE(WhenQueued(jobs->jobs(0)), last_sent + std::chrono::seconds(4))
      << "queued before the evidence had settled for 4 s";
}

// A steady stream never settles: the job starts retrain_settle_max after the
// count was reached.
TEST(Learning, UnsettledEvidenceIsLearnedAfterTheLongestSettle) {
  auto server = StartSettlingServer(std::chrono::hours(1), std::chrono::seconds(1));
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  const auto sent = std::chrono::system_clock::now();
  ROAR_ASSERT_OK(ObserveCells(client, imported));
  auto jobs = FirstJobs(client);
  ROAR_ASSERT_OK(jobs);
  ASSERT_GT(jobs->jobs_size(), 0) << "no job although retrain_settle_max passed";
  EXPECT_EQ(jobs->jobs(0).trigger(), "evidence");
  EXPECT_GE(WhenQueued(jobs->jobs(0)), sent + std::chrono::seconds(1));
}

TEST(Learning, AServerStoppedMidTrainingCancelsItsJobAndKeepsTheModel) {
  std::string db = FreshDatabase();
  auto server = StartServerWith(LearningServerOptions(db, {"ha"}));
  ASSERT_NE(server, nullptr);
  std::string job_id;
  int64_t active = 0;
  {
    Client client(ClientOptions{.address = server->address()});
    std::vector<TestCell> imported, held_out;
    ThorAffordances(&imported, &held_out);
    ROAR_ASSERT_OK(ObserveCells(client, imported));
    auto first = Train(client, "ha");
    ROAR_ASSERT_OK(first);
    active = first->model_version();
    v1::StartTrainingRequest endless;
    endless.set_learner("mmr");
    for (const auto& [k, v] : EndlessMmr()) (*endless.mutable_parameters())[k] = v;
    auto started = client.StartTraining(endless);
    ROAR_ASSERT_OK(started);
    job_id = started->job_id();
    ASSERT_TRUE(Running(client, job_id));
  }
  server->Shutdown();
  auto row = Psql(db, "SELECT state || '|' || error FROM roar.training_jobs WHERE id = " + job_id);
  EXPECT_EQ(row.out, "cancelled|cancelled: the server stopped\n") << row.err;
  EXPECT_EQ(Psql(db, "SELECT version FROM roar.models WHERE active").out,
            std::to_string(active) + "\n");
}

TEST(Learning, AServerKilledMidTrainingRestartsCleanly) {
  std::string db = FreshDatabase();
  std::vector<std::string> args = {"--db", db, "--learners", "ha", "--retrain-after-observations",
                                   "0"};
  std::string job_id;
  int64_t active = 0;
  {
    ServerProcess server(args);
    Client client(ClientOptions{.address = server.address()});
    std::vector<TestCell> imported, held_out;
    ThorAffordances(&imported, &held_out);
    ROAR_ASSERT_OK(ObserveCells(client, imported));
    auto first = Train(client, "ha");
    ROAR_ASSERT_OK(first);
    active = first->model_version();
    v1::StartTrainingRequest endless;
    endless.set_learner("mmr");
    for (const auto& [k, v] : EndlessMmr()) (*endless.mutable_parameters())[k] = v;
    auto started = client.StartTraining(endless);
    ROAR_ASSERT_OK(started);
    job_id = started->job_id();
    ASSERT_TRUE(Running(client, job_id));
    server.process().Signal(SIGKILL);
    server.process().Wait(std::chrono::seconds(10));
  }
  ServerProcess again(args);
  Client client(ClientOptions{.address = again.address()});
  auto job = client.GetJob(job_id);
  ROAR_ASSERT_OK(job);
  EXPECT_EQ(job->state(), v1::JOB_STATE_FAILED);
  EXPECT_NE(job->error().find("interrupted"), std::string::npos) << job->error();
  EXPECT_EQ(ActiveVersion(client), active);
  EXPECT_EQ(client.ListModels()->models_size(), 1);
  auto next = Train(client, "ha");
  ROAR_ASSERT_OK(next);
  EXPECT_EQ(next->state(), v1::JOB_STATE_SUCCEEDED) << next->error();
}

TEST(Learning, AnIdleServerWithLearnersOnSendsPostgresNoQueries) {
  std::string db = FreshDatabase();
  auto options = LearningServerOptions(db, {"ha"}, 100);
  options.learning.retrain_after = std::chrono::seconds(2);
  auto server = StartServerWith(options);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  std::vector<TestCell> imported, held_out;
  ThorAffordances(&imported, &held_out);
  ROAR_ASSERT_OK(ObserveCells(client, imported));
  ASSERT_TRUE(WaitFor([&] { return ActiveVersion(client) > 0; }, std::chrono::seconds(30)));
  std::this_thread::sleep_for(std::chrono::seconds(3));  // past --retrain-after
  ASSERT_EQ(client.ListJobs()->jobs_size(), 1) << "the evidence was seen by the first job";
  pqxx::connection watcher(db);
  auto starts = [&] {
    pqxx::work tx(watcher);
    std::map<int, std::string> out;
    for (const auto& r :
         tx.exec("SELECT pid, coalesce(query_start::text, '') FROM pg_stat_activity WHERE "
                 "datname = current_database() AND pid <> pg_backend_pid() AND backend_type = "
                 "'client backend'")) {
      out[r[0].as<int>()] = r[1].as<std::string>();
    }
    return out;
  };
  auto before = starts();
  std::this_thread::sleep_for(std::chrono::seconds(5));
  EXPECT_EQ(before, starts()) << "query_start of the server's backends advanced while idle";
}

// Every default GetAffordances answer (without its revision) of `objects`.
std::map<std::string, std::string> AnswersOf(Client& client, const std::set<std::string>& objects) {
  std::map<std::string, std::string> out;
  for (const auto& o : objects) {
    auto r = client.GetAffordances(o);
    if (!r.ok()) {
      out[o] = r.status().ToString();
      continue;
    }
    r->clear_revision();
    out[o] = r->SerializeAsString();
  }
  return out;
}

// The versions of the stored models, the active one marked.
std::vector<std::string> ModelsOf(Client& client) {
  std::vector<std::string> out;
  auto models = client.ListModels();
  if (!models.ok()) return {models.status().ToString()};
  for (const auto& m : models->models()) {
    out.push_back(std::to_string(m.version()) + (m.active() ? " active " : " ") + m.status() +
                  " " + std::to_string(m.prediction_count()));
  }
  return out;
}

// A database with a promoted ha model of planted relations; then a server on
// it whose training worker has `fault` and whose jobs have `limit` runs a
// job under a query loop: the job must fail with `reason`, the query loop
// see no error, and the models and every answer stay as they were.
void ExpectAFailingJobChangesNothing(TrainingFault fault, std::chrono::milliseconds limit,
                                     const std::string& reason) {
  std::string db = FreshDatabase();
  std::vector<TestCell> observed;
  std::set<TestCell> hidden;
  PlantedAffordances(300, 0.7, &observed, &hidden);
  const auto objects = ObjectsOf(observed);
  {
    auto trainer = StartServerWith(LearningServerOptions(db, {"ha"}));
    ASSERT_NE(trainer, nullptr);
    Client client(ClientOptions{.address = trainer->address()});
    ROAR_ASSERT_OK(ObserveCells(client, observed));
    auto first = Train(client, "ha");
    ROAR_ASSERT_OK(first);
    ASSERT_EQ(first->state(), v1::JOB_STATE_SUCCEEDED) << first->error();
  }
  auto options = LearningServerOptions(db, {"ha"});
  options.learning.fault = fault;
  options.learning.time_limit = limit;
  auto server = StartServerWith(options);
  ASSERT_NE(server, nullptr);
  Client client(ClientOptions{.address = server->address()});
  const int64_t active = ActiveVersion(client);
  ASSERT_GT(active, 0);
  ASSERT_TRUE(WaitFor([&] { return Serves(client, objects, active); }));
  const auto models = ModelsOf(client);
  const auto answers = AnswersOf(client, objects);

  // A robot's query loop for the whole job.
  std::atomic<bool> stop{false};
  std::atomic<int> calls{0}, errors{0};
  TestThread robot(
      [&] {
        Client reader(ClientOptions{.address = server->address(), .max_attempts = 1});
        for (uint64_t i = 0; !stop; ++i) {
          auto r = reader.GetAffordances("thing" + std::to_string((i * 7919) % 300));
          ++calls;
          if (!r.ok()) ++errors;
        }
      },
      [&] { stop = true; });
  v1::StartTrainingRequest req;
  req.set_learner("ha");
  auto started = client.StartTraining(req);
  ROAR_ASSERT_OK(started);
  auto job = WaitForJob(client, started->job_id());
  robot.Join();
  ROAR_ASSERT_OK(job);
  EXPECT_EQ(job->state(), v1::JOB_STATE_FAILED);
  EXPECT_NE(job->error().find(reason), std::string::npos) << job->error();
  EXPECT_EQ(job->model_version(), 0);
  EXPECT_GT(calls, 0);
  EXPECT_EQ(errors, 0) << "of " << calls << " queries during the job";

  EXPECT_EQ(ActiveVersion(client), active);
  EXPECT_EQ(ModelsOf(client), models);
  EXPECT_EQ(AnswersOf(client, objects), answers);
  // The training thread is free again (and runs into the same fault).
  auto next = client.StartTraining(req);
  ROAR_ASSERT_OK(next);
  auto again = WaitForJob(client, next->job_id());
  ROAR_ASSERT_OK(again);
  EXPECT_EQ(again->state(), v1::JOB_STATE_FAILED) << again->error();
  EXPECT_EQ(AnswersOf(client, objects), answers);
}

TEST(Learning, AJobOverItsTimeLimitIsStoppedAndLeavesServingAndTheActiveModelUntouched) {
  // The worker never ends by itself: only the limit ends the job.
  ExpectAFailingJobChangesNothing(TrainingFault::kHang, std::chrono::milliseconds(300),
                                  "exceeded its time limit (--training-time-limit 0.3 s)");
}

TEST(Learning, ACrashingTrainingWorkerFailsItsJobAndTheServerKeepsServing) {
  ExpectAFailingJobChangesNothing(TrainingFault::kCrash, std::chrono::hours(1),
                                  "killed by signal 11 (SIGSEGV)");
}

// A server whose training worker never ends by itself, with a job running.
struct HungJob {
  std::unique_ptr<Server> server;
  std::unique_ptr<Client> client;
  std::string id;
};

void StartHungJob(ServerOptions options, HungJob* job) {
  options.learning.fault = TrainingFault::kHang;
  job->server = StartServerWith(options);
  ASSERT_NE(job->server, nullptr);
  job->client = std::make_unique<Client>(ClientOptions{.address = job->server->address()});
  std::vector<TestCell> observed;
  std::set<TestCell> hidden;
  PlantedAffordances(50, 0.7, &observed, &hidden);
  ROAR_ASSERT_OK(ObserveCells(*job->client, observed));
  v1::StartTrainingRequest req;
  req.set_learner("ha");
  auto started = job->client->StartTraining(req);
  ROAR_ASSERT_OK(started);
  job->id = started->job_id();
  ASSERT_TRUE(Running(*job->client, job->id));
}

TEST(Learning, CancellingAJobKillsItsWorker) {
  HungJob job;
  ASSERT_NO_FATAL_FAILURE(StartHungJob(LearningServerOptions(FreshDatabase(), {"ha"}), &job));
  auto cancelled = job.client->CancelJob(job.id);
  ROAR_ASSERT_OK(cancelled);
  EXPECT_EQ(cancelled->state(), v1::JOB_STATE_CANCELLED) << cancelled->error();
  EXPECT_EQ(cancelled->error(), "cancelled by request");
}

// The processors this process may run on, ascending.
std::vector<int> AllowedCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  EXPECT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
  }
  return cpus;
}

// The "Cpus_allowed_list" line of /proc/<path>/status ("" when unreadable).
std::string CpusAllowed(const std::string& path) {
  std::ifstream in("/proc/" + path + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("Cpus_allowed_list:")) {
      return std::string(absl::StripAsciiWhitespace(line.substr(line.find(':') + 1)));
    }
  }
  return "";
}

TEST(TrainingCpus, AutoLeavesTheFirstProcessorToServingAndListsAreChecked) {
  const std::vector<int> allowed = AllowedCpus();
  ASSERT_FALSE(allowed.empty());
  auto all = ResolveTrainingCpus("all");
  ROAR_ASSERT_OK(all);
  EXPECT_TRUE(all->empty()) << "all: no restriction";
  auto automatic = ResolveTrainingCpus("auto");
  ROAR_ASSERT_OK(automatic);
  if (allowed.size() >= 2) {
    EXPECT_EQ(*automatic, std::vector<int>(allowed.begin() + 1, allowed.end()));
  } else {
    EXPECT_TRUE(automatic->empty()) << "one processor: nothing to keep for serving";
  }
  const int last = allowed.back();
  auto one = ResolveTrainingCpus(std::to_string(last));
  ROAR_ASSERT_OK(one);
  EXPECT_EQ(*one, std::vector<int>{last});
  auto range = ResolveTrainingCpus(absl::StrCat(allowed.front(), "-", last));
  ROAR_ASSERT_OK(range);
  EXPECT_EQ(*range, allowed);

  for (const std::string bad : {"", "x", "1,", "-1", "2-1", "1-x", "auto,1"}) {
    auto r = ResolveTrainingCpus(bad);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << "'" << bad << "'";
    EXPECT_NE(r.status().message().find("--training-cpus '" + bad + "'"), std::string::npos)
        << r.status();
  }
  auto absent = ResolveTrainingCpus(std::to_string(CPU_SETSIZE + 1));
  EXPECT_EQ(absent.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(absent.status().message().find("is not one this server may run on"),
            std::string::npos)
      << absent.status();
}

TEST(Learning, TheTrainingWorkKeepsToItsProcessorsAtItsNiceness) {
  const std::vector<int> allowed = AllowedCpus();
  const std::string cpu = std::to_string(allowed.back());
  std::string db = FreshDatabase();
  auto options = LearningServerOptions(db, {"ha"});
  options.learning.training_cpus = cpu;
  HungJob job;
  ASSERT_NO_FATAL_FAILURE(StartHungJob(options, &job));

  // The worker: this process's child roar-train-worker.
  std::vector<std::string> workers;
  ASSERT_TRUE(WaitFor([&] {
    workers.clear();
    for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
      const std::string pid = entry.path().filename().string();
      if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
      std::ifstream stat(entry.path() / "stat");
      std::string line;
      std::getline(stat, line);
      // pid (comm) state ppid ...
      auto close = line.rfind(')');
      if (close == std::string::npos || line.find("(roar-train-work") == std::string::npos) continue;
      std::istringstream rest(line.substr(close + 1));
      std::string state;
      pid_t ppid = 0;
      rest >> state >> ppid;
      if (ppid == getpid()) workers.push_back(pid);
    }
    return workers.size() == 1;
  })) << workers.size() << " workers";
  EXPECT_EQ(CpusAllowed(workers[0]), cpu);
  const pid_t worker = static_cast<pid_t>(std::stoi(workers[0]));
  const int nice = options.learning.training_nice;
  errno = 0;
  EXPECT_EQ(getpriority(PRIO_PROCESS, static_cast<id_t>(worker)), nice) << std::strerror(errno);
  EXPECT_EQ(sched_getscheduler(worker), sched_getscheduler(0))
      << "the worker keeps the normal policy: under SCHED_IDLE its processor would count as free";

  if (allowed.size() >= 2) {
    // The training thread, and no other thread of the server.
    int pinned = 0;
    for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
      const std::string tid = task.path().filename().string();
      if (CpusAllowed("self/task/" + tid) != cpu) continue;
      ++pinned;
      EXPECT_EQ(getpriority(PRIO_PROCESS, static_cast<id_t>(std::stoi(tid))), nice)
          << "the training thread";
    }
    EXPECT_EQ(pinned, 1) << "threads of this process restricted to processor " << cpu;
    // The training connection's backend (not the administration one).
    pqxx::connection c(db);
    pqxx::work w(c);
    int backends = 0, restricted = 0;
    for (const auto& row : w.exec("SELECT pid FROM pg_stat_activity WHERE application_name LIKE "
                                  "'roar-learning %'")) {
      ++backends;
      if (CpusAllowed(row[0].as<std::string>()) != cpu) continue;
      ++restricted;
      EXPECT_EQ(getpriority(PRIO_PROCESS, row[0].as<id_t>()), nice) << "the training backend";
    }
    EXPECT_GE(backends, 1);
    EXPECT_EQ(restricted, 1) << "of " << backends << " learning backends";
  }
  auto cancelled = job.client->CancelJob(job.id);
  ROAR_ASSERT_OK(cancelled);
  EXPECT_EQ(cancelled->state(), v1::JOB_STATE_CANCELLED) << cancelled->error();
}

TEST(Learning, AServerWithTrainingCpusItMayNotUseRefusesToStart) {
  auto options = LearningServerOptions(FreshDatabase(), {"ha"});
  options.learning.training_cpus = std::to_string(CPU_SETSIZE + 1);
  auto server = Server::Start(options);
  ASSERT_FALSE(server.ok());
  EXPECT_EQ(server.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(server.status().message().find("--training-cpus"), std::string::npos)
      << server.status();
}

}  // namespace
}  // namespace roar::server
