// Data and helpers of the background-learning tests: THOR_U's object-action
// relations with a held-out slice, a planted synthetic relation table, bulk
// observation and waiting for jobs and models.
#pragma once

#include <algorithm>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "roar/client/client.h"
#include "roar_testing.h"

namespace roar::testing {

// One (object, action, role) cell.
struct TestCell {
  std::string object, action, role;
  double score = 1;
  friend bool operator<(const TestCell& a, const TestCell& b) {
    return std::tie(a.object, a.action, a.role) < std::tie(b.object, b.action, b.role);
  }
};

// THOR_U's object-action relations (RoboCSE ground truth, gt.csv) as
// affordances: (o, ObjCanBe, a) is (o, a, null), (o, ObjUsedTo, a) is
// (o, a, with); ".o"/".a" suffixes dropped. `held_out` gets one relation of
// every object with at least 4 (chosen by a fixed seed), `imported` the rest.
inline void ThorAffordances(std::vector<TestCell>* imported, std::vector<TestCell>* held_out) {
  std::ifstream in(SourcePath("tests/data/robocse-thor-u/gt.csv"));
  std::string line;
  std::getline(in, line);
  std::map<std::string, std::set<TestCell>> by_object;
  auto strip = [](std::string s) { return s.substr(0, s.rfind('.')); };
  while (std::getline(in, line)) {
    auto a = line.find(','), b = line.find(',', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    std::string head = line.substr(0, a), rel = line.substr(a + 1, b - a - 1),
                tail = line.substr(b + 1);
    if (rel != "ObjCanBe" && rel != "ObjUsedTo") continue;
    TestCell c{strip(head), strip(tail), rel == "ObjCanBe" ? "null" : "with"};
    by_object[c.object].insert(c);
  }
  std::mt19937 rng(7);
  for (const auto& [object, cells] : by_object) {
    std::vector<TestCell> v(cells.begin(), cells.end());
    size_t out = v.size() >= 4 ? rng() % v.size() : v.size();
    for (size_t i = 0; i < v.size(); ++i) (i == out ? held_out : imported)->push_back(v[i]);
  }
}

// A planted relation table: `objects` objects of 10 types over 10 actions x
// 5 roles; each type holds a fixed random 40 % of the 50 columns; `observed`
// of each object's true cells are returned in `observed_cells`, the other
// true cells in `hidden`.
inline void PlantedAffordances(int objects, double observed, std::vector<TestCell>* observed_cells,
                               std::set<TestCell>* hidden) {
  std::mt19937 rng(11);
  const char* roles[] = {"null", "with", "from", "to", "on"};
  std::vector<std::vector<bool>> holds(10, std::vector<bool>(50));
  for (auto& type : holds) {
    for (size_t c = 0; c < type.size(); ++c) type[c] = rng() % 100 < 40;
  }
  std::uniform_real_distribution<double> u(0, 1);
  for (int o = 0; o < objects; ++o) {
    for (int c = 0; c < 50; ++c) {
      if (!holds[o % 10][c]) continue;
      TestCell cell{"thing" + std::to_string(o), "act" + std::to_string(c / 5), roles[c % 5]};
      if (u(rng) < observed) {
        observed_cells->push_back(cell);
      } else {
        hidden->insert(cell);
      }
    }
  }
}

// Observes the cells (source import) in batches and waits until the read
// model shows the last object.
inline absl::Status ObserveCells(Client& client, const std::vector<TestCell>& cells,
                                 size_t batch = 5000) {
  for (size_t i = 0; i < cells.size(); i += batch) {
    v1::ObserveRequest req;
    for (size_t j = i; j < std::min(cells.size(), i + batch); ++j) {
      auto* o = req.add_observations();
      o->set_object(cells[j].object);
      o->set_action(cells[j].action);
      o->set_role(cells[j].role);
      o->set_score(cells[j].score);
      o->set_source(v1::SOURCE_IMPORT);
    }
    if (auto r = client.Observe(req); !r.ok()) return r.status();
  }
  if (cells.empty()) return absl::OkStatus();
  const std::string& last = cells.back().object;
  if (!WaitFor([&] { return client.GetAffordances(last).ok(); }, std::chrono::seconds(20))) {
    return absl::DeadlineExceededError("the read model does not show " + last);
  }
  return absl::OkStatus();
}

// Waits for a job to end (succeeded, failed, cancelled or skipped) and returns it;
// the bound only stops a hung job from hanging the suite (a busy machine can
// take minutes for what takes seconds on a quiet one).
inline absl::StatusOr<v1::Job> WaitForJob(Client& client, const std::string& id,
                                          std::chrono::seconds timeout = std::chrono::seconds(600)) {
  absl::StatusOr<v1::Job> job;
  WaitFor(
      [&] {
        job = client.GetJob(id);
        return !job.ok() || job->state() == v1::JOB_STATE_SUCCEEDED ||
               job->state() == v1::JOB_STATE_FAILED || job->state() == v1::JOB_STATE_CANCELLED ||
               job->state() == v1::JOB_STATE_SKIPPED;
      },
      timeout);
  return job;
}

// Starts a training job and waits for it to end.
inline absl::StatusOr<v1::Job> Train(Client& client, const std::string& learner,
                                     std::map<std::string, std::string> params = {}) {
  v1::StartTrainingRequest req;
  req.set_learner(learner);
  for (auto& [k, v] : params) (*req.mutable_parameters())[k] = v;
  auto started = client.StartTraining(req);
  if (!started.ok()) return started.status();
  return WaitForJob(client, started->job_id());
}

// The active model's version (0: none).
inline int64_t ActiveVersion(Client& client) {
  auto models = client.ListModels();
  if (!models.ok()) return -1;
  for (const auto& m : models->models()) {
    if (m.active()) return m.version();
  }
  return 0;
}

// The model of a version from ListModels (an empty one if absent).
inline v1::Model ModelOf(Client& client, int64_t version) {
  auto models = client.ListModels();
  if (models.ok()) {
    for (const auto& m : models->models()) {
      if (m.version() == version) return m;
    }
  }
  return v1::Model();
}

// The inferred cells the server serves for these objects: (object, action,
// role) -> (score, model version).
inline std::map<std::tuple<std::string, std::string, std::string>, std::pair<double, int64_t>>
InferredOf(Client& client, const std::set<std::string>& objects) {
  std::map<std::tuple<std::string, std::string, std::string>, std::pair<double, int64_t>> out;
  for (const auto& o : objects) {
    auto r = client.GetAffordances(o);
    if (!r.ok()) continue;
    for (const auto& a : r->affordances()) {
      if (a.provenance() == v1::PROVENANCE_INFERRED) {
        out[{o, a.action(), a.role()}] = {a.score(), a.model_version()};
      }
    }
  }
  return out;
}

// Options of a server over `conninfo` with learning as given.
inline server::ServerOptions LearningServerOptions(const std::string& conninfo,
                                                   std::vector<std::string> learners,
                                                   uint64_t retrain_after_observations = 0) {
  server::ServerOptions o = ServerOptionsFor(conninfo);
  o.learning.learners = std::move(learners);
  o.learning.retrain_after_observations = retrain_after_observations;
  o.learning.retrain_after = std::chrono::seconds(0);
  return o;
}

// A server started with `options` (nullptr and a test failure if it fails).
inline std::unique_ptr<server::Server> StartServerWith(server::ServerOptions options) {
  auto s = server::Server::Start(std::move(options));
  if (!s.ok()) {
    ADD_FAILURE() << "starting the server: " << s.status();
    return nullptr;
  }
  return std::move(*s);
}

// Parameters that make mmr train until cancelled (for cancel and restart
// tests): the most coordinate-descent passes mmr allows, each over 1000
// sampled negatives per known cell (tens of minutes on THOR_U; the fit
// checks for a stop every 1024 updates).
inline std::map<std::string, std::string> EndlessMmr() {
  return {{"epochs", "10000"}, {"negatives", "1000"}, {"calibration", "train"}};
}

}  // namespace roar::testing
