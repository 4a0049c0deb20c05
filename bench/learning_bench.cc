// roar-bench-learning: background learning against serving on one server
// (embedded PostgreSQL, loopback gRPC). Measures, in one run: GetAffordances
// latency without a training job (the baseline) and while training jobs run;
// the time from the last of N observations to a promoted model served (the
// schedule's evidence trigger, training, COPY, promotion, read-model reload);
// and predictions written per second, next to a plain COPY of the same rows
// into an unindexed scratch table (the database's ceiling).
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <pqxx/pqxx>
#include <random>
#include <thread>

#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/common/status.h"
#include "roar/server/server.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = roar::v1;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

[[noreturn]] void Die(const std::string& what, const absl::Status& s) {
  std::cerr << "roar-bench-learning: " << what << ": " << s << "\n";
  std::exit(1);
}

// Planted relations: objects of 10 types over 10 actions x 5 roles; a type
// holds a fixed random 40 % of the 50 columns and 70 % of an object's true
// cells are observed. Objects are added until `observations` cells are;
// every Observe holds whole objects (one evidence notification each).
std::vector<v1::ObserveRequest> PlantedBatches(int observations, int batch, int* objects) {
  std::mt19937 rng(11);
  const char* roles[] = {"null", "with", "from", "to", "on"};
  std::vector<std::vector<bool>> holds(10, std::vector<bool>(50));
  for (auto& type : holds) {
    for (size_t c = 0; c < type.size(); ++c) type[c] = rng() % 100 < 40;
  }
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<v1::ObserveRequest> out(1);
  int n = 0, o = 0;
  for (; n < observations; ++o) {
    if (out.back().observations_size() >= batch) out.emplace_back();
    for (int c = 0; c < 50 && n < observations; ++c) {
      if (!holds[o % 10][c] || u(rng) >= 0.7) continue;
      auto* obs = out.back().add_observations();
      obs->set_object("thing" + std::to_string(o));
      obs->set_action("act" + std::to_string(c / 5));
      obs->set_role(roles[c % 5]);
      obs->set_score(1);
      obs->set_source(v1::SOURCE_IMPORT);
      ++n;
    }
  }
  *objects = o;
  return out;
}

// One GetAffordances call: when it was sent (wall clock, seconds since the
// epoch, comparable with the job's timestamps) and how long it took (ms).
struct Call {
  double sent = 0;
  double ms = 0;
};

double EpochSeconds(std::chrono::system_clock::time_point t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}

double EpochSeconds(const google::protobuf::Timestamp& t) { return t.seconds() + t.nanos() * 1e-9; }

// The nanoseconds a task of this process spent runnable but waiting for a
// processor (/proc schedstat), or -1 when it is gone; `training`: whether it
// runs at a niceness above the process's (the training thread).
int64_t RunQueueWaitNs(const std::string& task_dir, bool* training = nullptr) {
  std::ifstream stat(task_dir + "/schedstat");
  uint64_t exec = 0, wait = 0;
  if (!(stat >> exec >> wait)) return -1;
  if (training != nullptr) {
    const std::string tid = std::filesystem::path(task_dir).filename().string();
    errno = 0;
    const int nice = getpriority(PRIO_PROCESS, static_cast<id_t>(std::stoi(tid)));
    *training = errno == 0 && nice > getpriority(PRIO_PROCESS, 0);
  }
  return static_cast<int64_t>(wait);
}

// Run-queue wait of every task of this process by id.
std::map<std::string, int64_t> RunQueueWaits() {
  std::map<std::string, int64_t> out;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/task")) {
    out[e.path().filename().string()] = RunQueueWaitNs(e.path().string());
  }
  return out;
}

// Run-queue waits over a window: of the server's threads (the tasks alive at
// both ends but for the training thread) and of the client threads.
struct Waits {
  double server_ms = 0, client_ms = 0;
};

// GetAffordances calls from `threads` threads at `rate` calls/s in total (0:
// closed loop) until `done()`; counts the failed calls.
template <typename Done>
std::vector<Call> QueryLoad(const std::string& address, int threads, double rate, int objects,
                            Done done, uint64_t* errors, Waits* waits) {
  std::vector<std::vector<Call>> lat(threads);
  std::vector<int64_t> client_wait(threads, 0);
  const auto server_before = RunQueueWaits();
  std::atomic<uint64_t> failed{0};
  std::atomic<bool> stop{false};
  std::vector<std::thread> pool;
  const auto start = Clock::now();
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      const int64_t wait_before = RunQueueWaitNs("/proc/thread-self");
      roar::Client client(roar::ClientOptions{.address = address});
      std::mt19937 rng(static_cast<uint32_t>(t + 1));
      auto next = start + std::chrono::duration<double>(rate > 0 ? t / rate : 0);
      while (!stop) {
        if (rate > 0) {
          std::this_thread::sleep_until(next);
          next += std::chrono::duration<double>(threads / rate);
        }
        const double sent = EpochSeconds(std::chrono::system_clock::now());
        auto t0 = Clock::now();
        auto r = client.GetAffordances("thing" + std::to_string(rng() % objects));
        lat[t].push_back(
            Call{sent, std::chrono::duration<double, std::milli>(Clock::now() - t0).count()});
        if (!r.ok()) ++failed;
      }
      client_wait[t] = RunQueueWaitNs("/proc/thread-self") - wait_before;
    });
  }
  // Polled 4 times a second: the poll itself (GetJob reads the job's row)
  // must not be a load the baseline does not have.
  while (!done()) std::this_thread::sleep_for(std::chrono::milliseconds(250));
  stop = true;
  for (auto& th : pool) th.join();
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/task")) {
    bool training = false;
    const int64_t now = RunQueueWaitNs(e.path().string(), &training);
    auto before = server_before.find(e.path().filename().string());
    if (training || now < 0 || before == server_before.end() || before->second < 0) continue;
    waits->server_ms += (now - before->second) * 1e-6;
  }
  for (int64_t w : client_wait) waits->client_ms += w * 1e-6;
  std::vector<Call> all;
  for (auto& v : lat) all.insert(all.end(), v.begin(), v.end());
  *errors = failed;
  return all;
}

// The phases of a finished job, as its log names them: [begin, end) wall
// clock seconds each. Log lines start with "S s: " (seconds since the job
// began); the last one ("model N promoted ...") is written just before the
// commit; after it, the read model swaps in the promoted model.
struct Phase {
  std::string name;
  double begin = 0, end = 0;
};

std::vector<Phase> PhasesOf(const v1::Job& job, double window_end) {
  const double started = EpochSeconds(job.started_at());
  const double finished = EpochSeconds(job.finished_at());
  const std::pair<const char*, const char*> names[] = {
      {"reading the training data", "read the training data (PostgreSQL) and build the tensor"},
      {"validating", "validation fit and scoring"},
      {"; fitting", "fit"},
      {"predicting", "predict the unknown cells"},
      {"storing the model", "store: COPY of the predictions, promotion, commit"},
  };
  std::vector<Phase> out;
  double stored = finished;
  for (const auto& line : job.log()) {
    const double at = started + std::atof(line.c_str());
    if (line.find("predictions written in") != std::string::npos) stored = std::max(stored, at);
    for (const auto& [key, name] : names) {
      if (line.find(key) == std::string::npos) continue;
      if (!out.empty()) out.back().end = at;
      out.push_back(Phase{name, at, at});
    }
  }
  if (!out.empty()) out.back().end = stored;
  out.push_back(Phase{"after the job: commit, the read model reloads the promoted model", stored,
                      window_end});
  return out;
}

// The model of `version`, polled from ListModels.
absl::StatusOr<v1::Model> ModelOf(roar::Client& client, int64_t version) {
  ROAR_ASSIGN_OR_RETURN(v1::ListModelsResponse models, client.ListModels());
  for (const auto& m : models.models()) {
    if (m.version() == version) return m;
  }
  return absl::NotFoundError("model " + std::to_string(version));
}

// The seconds COPY took for the log line "... N predictions written in X s".
double CopySecondsOf(const v1::Job& job) {
  for (const auto& line : job.log()) {
    auto at = line.find("predictions written in ");
    if (at != std::string::npos) return std::atof(line.c_str() + at + 23);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int observations = 100000, batch = 5000, threads = 2, jobs = 3;
  double rate = 1000;
  std::string learner = "ha", dir = "/tmp/roar-bench-learning";
  bool json = false;
  roar::cli::ArgParser args(
      "roar-bench-learning", "[options]",
      "Measures background learning against serving on one server over an embedded\n"
      "PostgreSQL: GetAffordances latency without and during training jobs (same run),\n"
      "the time from the last observation to a promoted model, predictions written per\n"
      "second next to a plain COPY of the same rows.");
  args.Option("observations", &observations, "N", "observations of the planted relations")
      .Option("batch", &batch, "N", "observations per Observe (whole objects)")
      .Option("learner", &learner, "ha|mmr", "the learner trained")
      .Option("threads", &threads, "N", "query threads")
      .Option("rate", &rate, "QPS", "GetAffordances calls per second in total (0: closed loop)")
      .Option("jobs", &jobs, "N", "rounds of (a training job, as long without)")
      .Option("dir", &dir, "DIR", "where the embedded cluster lives (wiped first)")
      .Flag("json", &json, "print the results as JSON");
  if (auto exit_code = args.ParseMain(argc, argv)) return *exit_code;
  if (observations < 1 || batch < 1 || threads < 1 || jobs < 1 || rate < 0) {
    std::cerr << "roar-bench-learning: --observations, --batch, --threads and --jobs must be >= "
                 "1, --rate >= 0\n";
    return 2;
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir);

  int objects = 0;
  auto batches = PlantedBatches(observations, batch, &objects);
  roar::server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.data_dir = dir;
  o.durable = false;
  o.learning.learners = {learner};
  // One evidence notification per object: the schedule starts a job once
  // the last batch is committed.
  o.learning.retrain_after_observations = static_cast<uint64_t>(objects);
  o.learning.retrain_after = std::chrono::seconds(0);
  std::cerr << "starting the server...\n";
  auto server = roar::server::Server::Start(o);
  if (!server.ok()) Die("starting the server", server.status());
  const std::string address = (*server)->address();
  roar::Client client(roar::ClientOptions{.address = address});

  // 1. Observations in; the schedule trains; time to the promoted model.
  std::cerr << "observing " << observations << " cells of " << objects << " objects...\n";
  const auto import_start = Clock::now();
  for (const auto& req : batches) {
    if (auto r = client.Observe(req); !r.ok()) Die("Observe", r.status());
  }
  const double import_s = Seconds(import_start);
  const auto last_observation = Clock::now();
  v1::Job first_job;
  v1::Model first_model;
  while (true) {
    auto listed = client.ListJobs();
    if (!listed.ok()) Die("ListJobs", listed.status());
    bool found = false;
    for (const auto& j : listed->jobs()) {
      if (j.state() == v1::JOB_STATE_FAILED || j.state() == v1::JOB_STATE_CANCELLED) {
        Die("the scheduled job", absl::InternalError(j.error()));
      }
      if (j.state() != v1::JOB_STATE_SUCCEEDED) continue;
      auto m = ModelOf(client, j.model_version());
      if (!m.ok()) Die("ListModels", m.status());
      // The model must have seen every observation and be served.
      if (m->active() && m->data_snapshot().find("\"observations\": " +
                                                 std::to_string(observations)) != std::string::npos) {
        first_job = j;
        first_model = *m;
        found = true;
      }
    }
    if (found) break;
    if (Seconds(last_observation) > 1800) Die("waiting", absl::DeadlineExceededError("no model"));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Served: a GetAffordances answer carries the new model's version.
  while (true) {
    bool served = false;
    for (int i = 0; i < 50 && !served; ++i) {
      auto r = client.GetAffordances("thing" + std::to_string(i));
      if (!r.ok()) continue;
      for (const auto& a : r->affordances()) {
        served = served || (a.provenance() == v1::PROVENANCE_INFERRED &&
                            a.model_version() == first_model.version());
      }
    }
    if (served) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const double to_promoted_s = Seconds(last_observation);
  const double train_s =
      (first_job.finished_at().seconds() - first_job.started_at().seconds()) +
      (first_job.finished_at().nanos() - first_job.started_at().nanos()) * 1e-9;
  const double copy_s = CopySecondsOf(first_job);
  const uint64_t predictions = first_model.prediction_count();

  // 2. The query load while a training job runs (promoted: the read model
  // also swaps in its predictions), then the same load for as long without
  // training: `jobs` rounds, interleaved so that both see the same
  // background load of the machine.
  std::cerr << jobs << " rounds: one " << learner
            << " training job under the query load, then as long without\n";
  uint64_t base_errors = 0, train_errors = 0;
  std::vector<double> base, during;
  double base_s = 0, during_s = 0;
  Waits base_waits, train_waits;
  // Per round: the calls during training and the job's phases.
  std::vector<std::pair<std::vector<Call>, std::vector<Phase>>> rounds;
  for (int round = 0; round < jobs; ++round) {
    v1::StartTrainingRequest req;
    req.set_learner(learner);
    auto started = client.StartTraining(req);
    if (!started.ok()) Die("StartTraining", started.status());
    const auto t0 = Clock::now();
    uint64_t errors = 0;
    auto lat = QueryLoad(
        address, threads, rate, objects,
        [&] {
          auto j = client.GetJob(started->job_id());
          if (!j.ok()) Die("GetJob", j.status());
          if (j->state() == v1::JOB_STATE_QUEUED || j->state() == v1::JOB_STATE_RUNNING) {
            return false;
          }
          if (j->state() != v1::JOB_STATE_SUCCEEDED) {
            Die("training", absl::InternalError(j->error()));
          }
          return true;
        },
        &errors, &train_waits);
    const double d = Seconds(t0);
    during_s += d;
    train_errors += errors;
    for (const auto& c : lat) during.push_back(c.ms);
    auto job = client.GetJob(started->job_id());
    if (!job.ok()) Die("GetJob", job.status());
    rounds.emplace_back(std::move(lat),
                        PhasesOf(*job, EpochSeconds(std::chrono::system_clock::now())));
    const auto t1 = Clock::now();
    lat = QueryLoad(address, threads, rate, objects, [&] { return Seconds(t1) >= d; }, &errors,
                    &base_waits);
    base_s += Seconds(t1);
    base_errors += errors;
    for (const auto& c : lat) base.push_back(c.ms);
  }
  const int jobs_done = jobs;

  // 4. The ceiling of predictions per second: the same number of rows COPY'd
  // into a scratch table without keys or indexes, in one transaction.
  double raw_copy_s = 0;
  try {
    pqxx::connection c((*server)->db_conninfo());
    pqxx::work tx(c);
    tx.exec(
        "CREATE TEMP TABLE scratch (model_version bigint, object text, action text, role text, "
        "score double precision, confidence double precision)");
    auto t0 = Clock::now();
    {
      pqxx::stream_to copy(tx, "scratch",
                           std::vector<std::string>{"model_version", "object", "action", "role",
                                                    "score", "confidence"});
      for (uint64_t i = 0; i < predictions; ++i) {
        copy << std::make_tuple(int64_t{1}, "thing" + std::to_string(i / 20),
                                "act" + std::to_string(i % 10), std::string("with"), 0.75, 0.5);
      }
      copy.complete();
    }
    tx.commit();
    raw_copy_s = Seconds(t0);
  } catch (const std::exception& e) {
    Die("the COPY baseline", absl::UnavailableError(e.what()));
  }

  const double p50_base = Percentile(base, 0.5), p99_base = Percentile(base, 0.99);
  const double p50_train = Percentile(during, 0.5), p99_train = Percentile(during, 0.99);
  const double ratio = p99_base > 0 ? p99_train / p99_base : 0;
  if (json) {
    std::printf(
        "{\"observations\":%d,\"objects\":%d,\"learner\":\"%s\",\"import_s\":%.3f,"
        "\"to_promoted_s\":%.3f,\"train_s\":%.3f,\"predictions\":%llu,\"copy_s\":%.3f,"
        "\"predictions_per_s\":%.0f,\"raw_copy_per_s\":%.0f,\"rate\":%.0f,\"threads\":%d,"
        "\"baseline\":{\"calls\":%zu,\"s\":%.2f,\"p50_ms\":%.3f,\"p99_ms\":%.3f,\"max_ms\":%.3f,"
        "\"errors\":%llu},\"training\":{\"jobs\":%d,\"calls\":%zu,\"s\":%.2f,\"p50_ms\":%.3f,"
        "\"p99_ms\":%.3f,\"max_ms\":%.3f,\"errors\":%llu},\"p99_ratio\":%.3f}\n",
        observations, objects, learner.c_str(), import_s, to_promoted_s, train_s,
        static_cast<unsigned long long>(predictions), copy_s,
        copy_s > 0 ? predictions / copy_s : 0, raw_copy_s > 0 ? predictions / raw_copy_s : 0, rate,
        threads, base.size(), base_s, p50_base, p99_base, Percentile(base, 1.0),
        static_cast<unsigned long long>(base_errors), jobs_done, during.size(), during_s,
        p50_train, p99_train, Percentile(during, 1.0),
        static_cast<unsigned long long>(train_errors), ratio);
  } else {
    std::printf("| measurement | calls | p50 ms | p99 ms | max ms | errors |\n");
    std::printf("|---|---:|---:|---:|---:|---:|\n");
    std::printf("| GetAffordances, no training (%.1f s, interleaved) | %zu | %.3f | %.3f | %.3f | %llu |\n",
                base_s, base.size(), p50_base, p99_base, Percentile(base, 1.0),
                static_cast<unsigned long long>(base_errors));
    std::printf(
        "| GetAffordances during %d %s jobs (%.1f s) | %zu | %.3f | %.3f | %.3f | %llu |\n",
        jobs_done, learner.c_str(), during_s, during.size(), p50_train, p99_train,
        Percentile(during, 1.0), static_cast<unsigned long long>(train_errors));
    std::printf("\n| measurement | value |\n|---|---:|\n");
    std::printf("| p99 during training / p99 without (target <= 1.5) | %.2f |\n", ratio);
    std::printf("| %d observations (%d objects) imported in | %.2f s |\n", observations, objects,
                import_s);
    std::printf("| last observation -> promoted model served | %.2f s |\n", to_promoted_s);
    std::printf("| of which the training job (started -> succeeded) | %.2f s |\n", train_s);
    std::printf(
        "| run-queue wait per call, server threads (but the training thread): no training / "
        "during | %.1f / %.1f us |\n",
        base.empty() ? 0 : 1e3 * base_waits.server_ms / base.size(),
        during.empty() ? 0 : 1e3 * train_waits.server_ms / during.size());
    std::printf("| run-queue wait per call, client threads: no training / during | %.1f / %.1f us |\n",
                base.empty() ? 0 : 1e3 * base_waits.client_ms / base.size(),
                during.empty() ? 0 : 1e3 * train_waits.client_ms / during.size());
    std::printf("| predictions stored by the model | %llu |\n",
                static_cast<unsigned long long>(predictions));
    std::printf("| predictions written (COPY into roar.predictions, keyed) | %.0f /s |\n",
                copy_s > 0 ? predictions / copy_s : 0);
    std::printf("| baseline: plain COPY of as many rows into a scratch table | %.0f /s |\n",
                raw_copy_s > 0 ? predictions / raw_copy_s : 0);
    // Where the slow calls were: each call during training by the phase of
    // its job it was sent in; "slow" is above the p99 without training.
    std::vector<std::string> order = {"queued (before the job began)"};
    std::map<std::string, std::pair<double, std::vector<double>>> by_phase;
    for (const auto& [calls, phases] : rounds) {
      for (const auto& p : phases) {
        if (!by_phase.count(p.name)) order.push_back(p.name);
        by_phase[p.name].first += p.end - p.begin;
      }
      for (const auto& c : calls) {
        std::string name = order.front();
        for (const auto& p : phases) {
          if (c.sent >= p.begin) name = p.name;
        }
        by_phase[name].second.push_back(c.ms);
      }
    }
    std::printf("\n| phase of the job (%d jobs) | s | calls | p50 ms | p99 ms | calls > p99 without |\n",
                jobs_done);
    std::printf("|---|---:|---:|---:|---:|---:|\n");
    for (const auto& name : order) {
      const auto& [secs, lat] = by_phase[name];
      const auto slow = std::count_if(lat.begin(), lat.end(), [&](double ms) { return ms > p99_base; });
      std::printf("| %s | %.2f | %zu | %.3f | %.3f | %td |\n", name.c_str(), secs, lat.size(),
                  Percentile(lat, 0.5), Percentile(lat, 0.99), slow);
    }
  }
  (*server)->Shutdown();
  return base_errors == 0 && train_errors == 0 ? 0 : 1;
}
