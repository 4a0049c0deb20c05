// roar-bench-substitution-quality: how good the substitutes are that a running server finds,
// known-only next to the ha and mmr models it trains and serves (same run). Substitution
// tasks come from the RoboCSE THOR_U ground truth with a share of the cells withheld from
// ROAR; the served predictions' calibration is measured against the same ground truth; and
// the paper's salad cases are run after training on the salad knowledge.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/common/status.h"
#include "roar/server/server.h"

namespace {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;
namespace v1 = roar::v1;

// An (object, action, role) cell; for THOR_U (head, relation, tail).
using CellKey = std::tuple<std::string, std::string, std::string>;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// std::getline without the '\r' of a CRLF line end (gt.csv has them).
bool ReadLine(std::istream& in, std::string& line) {
  if (!std::getline(in, line)) return false;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

// The ground truth of THOR_U: every true triple of gt.csv.
struct GroundTruth {
  std::vector<CellKey> cells;                           // in file order
  std::set<CellKey> truth;                              // the same, for lookups
  std::map<std::string, std::vector<size_t>> cells_of;  // head -> indices into cells
  std::map<std::pair<std::string, std::string>, std::string> predicates;  // column -> name
};

// The planning-predicate name of a THOR_U column: "<relation>_<tail>" with every character
// but letters, digits and '_' turned into '_' (ObjCanBe, stow.a -> ObjCanBe_stow_a).
std::string PredicateName(const std::string& relation, const std::string& tail) {
  std::string name = relation + "_" + tail;
  for (char& c : name) {
    const bool plain = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    if (!plain) c = '_';
  }
  return name;
}

// Reads gt.csv (header head,relation,tail); errors name the file and line.
absl::StatusOr<GroundTruth> LoadGroundTruth(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError("cannot read " + path);
  GroundTruth gt;
  std::string line;
  ReadLine(in, line);
  if (line != "head,relation,tail") {
    return absl::InvalidArgumentError(path + ":1: expected the header head,relation,tail");
  }
  std::set<std::string> names;
  for (int number = 2; ReadLine(in, line); ++number) {
    if (line.empty()) continue;
    std::vector<std::string> f = absl::StrSplit(line, ',');
    if (f.size() != 3 || f[0].empty() || f[1].empty() || f[2].empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", number, ": expected head,relation,tail"));
    }
    CellKey cell{f[0], f[1], f[2]};
    if (!gt.truth.insert(cell).second) continue;
    gt.cells_of[f[0]].push_back(gt.cells.size());
    gt.cells.push_back(cell);
    auto [it, added] = gt.predicates.try_emplace({f[1], f[2]}, PredicateName(f[1], f[2]));
    if (added && !names.insert(it->second).second) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", number, ": predicate name '", it->second, "' of two columns"));
    }
  }
  return gt;
}

// One FindSubstitutes question and its answer key.
struct Task {
  std::string missing;
  std::vector<std::string> required;  // predicates (empty: the server takes the missing's)
  std::vector<std::string> scene;
  // Every object that holds all of the required affordances in the ground truth; a chosen
  // object outside it lacks one.
  std::set<std::string> true_substitutes;
};

// Substitution tasks from the ground truth, as the issue defines them: an object o with a
// random 1-2 of its true cells as R(o), such that another object holds all of R(o); a scene
// of up to 3 of those true substitutes and 5 other objects that are not. Only THOR_U's
// objects (names ending in ".o") take part; rooms, locations, materials, actions and states
// are knowledge, not things to hand a robot.
std::vector<Task> MakeTasks(const GroundTruth& gt, int count, std::mt19937& rng) {
  std::vector<std::string> objects;
  for (const auto& [head, cells] : gt.cells_of) {
    if (head.size() > 2 && head.ends_with(".o")) objects.push_back(head);
  }
  auto holds_all = [&](const std::string& object, const std::vector<size_t>& cells) {
    return std::all_of(cells.begin(), cells.end(), [&](size_t c) {
      return gt.truth.count({object, std::get<1>(gt.cells[c]), std::get<2>(gt.cells[c])}) > 0;
    });
  };
  std::vector<Task> tasks;
  for (int attempt = 0; static_cast<int>(tasks.size()) < count && attempt < 1000 * count;
       ++attempt) {
    const std::string& o = objects[rng() % objects.size()];
    std::vector<size_t> own = gt.cells_of.at(o);
    std::shuffle(own.begin(), own.end(), rng);
    own.resize(std::min<size_t>(own.size(), 1 + rng() % 2));
    Task task;
    task.missing = o;
    std::vector<std::string> others;
    for (const auto& x : objects) {
      if (x == o) continue;
      if (holds_all(x, own)) {
        task.true_substitutes.insert(x);
      } else {
        others.push_back(x);
      }
    }
    if (task.true_substitutes.empty() || others.size() < 5) continue;
    for (size_t c : own) {
      task.required.push_back(
          gt.predicates.at({std::get<1>(gt.cells[c]), std::get<2>(gt.cells[c])}));
    }
    std::vector<std::string> subs(task.true_substitutes.begin(), task.true_substitutes.end());
    std::shuffle(subs.begin(), subs.end(), rng);
    std::shuffle(others.begin(), others.end(), rng);
    task.scene.assign(subs.begin(), subs.begin() + std::min<size_t>(3, subs.size()));
    task.scene.insert(task.scene.end(), others.begin(), others.begin() + 5);
    std::shuffle(task.scene.begin(), task.scene.end(), rng);
    tasks.push_back(std::move(task));
  }
  return tasks;
}

// What one configuration's answers to the tasks were worth.
struct Quality {
  int tasks = 0;
  int answered = 0;            // tasks with at least one substitute
  int first_true = 0;          // ... whose first substitute is a true substitute
  int first_false = 0;         // ... whose first substitute lacks a required affordance
  int64_t returned = 0;        // substitutes returned in all
  int64_t true_returned = 0;   // of them true substitutes
  int64_t true_in_scenes = 0;  // true substitutes the scenes held
  int64_t unknown_scene = 0;   // scene objects ROAR never heard of
  double Precision() const { return tasks ? double(first_true) / tasks : 0; }
  double Recall() const { return true_in_scenes ? double(true_returned) / true_in_scenes : 0; }
  double FalseRate() const { return tasks ? double(first_false) / tasks : 0; }
};

// One answer for the report: "missing -> substitute rank, ..." with each substitute marked
// "(inferred)" when some required predicate of it is a prediction.
std::string AnswerText(const Task& t, const v1::FindSubstitutesResponse& r) {
  std::vector<std::string> names;
  for (const auto& m : r.substitutes()) {
    const bool inferred = std::any_of(
        m.evidence().begin(), m.evidence().end(),
        [](const v1::PredicateEvidence& e) { return e.provenance() == v1::PROVENANCE_INFERRED; });
    names.push_back(
        absl::StrFormat("%s %.2f%s", m.object(), m.rank(), inferred ? " (inferred)" : ""));
  }
  return t.missing + " -> " + (names.empty() ? "none" : absl::StrJoin(names, ", "));
}

// Asks the server every task, with or without inferred knowledge (inferred predicates held
// from `min_inferred_score` when given, else from the default 0.5); with `answers`, keeps
// the text of each answer there.
absl::StatusOr<Quality> RunTasks(roar::Client& client, const std::vector<Task>& tasks,
                                 bool include_inferred, std::optional<double> min_inferred_score,
                                 std::vector<std::string>* answers) {
  Quality q;
  for (const Task& t : tasks) {
    v1::FindSubstitutesRequest req;
    req.set_missing_object(t.missing);
    for (const auto& p : t.required) req.add_required_predicates(p);
    for (const auto& s : t.scene) req.add_scene_objects(s);
    req.set_include_inferred(include_inferred);
    if (min_inferred_score) req.set_min_inferred_score(*min_inferred_score);
    ROAR_ASSIGN_OR_RETURN(v1::FindSubstitutesResponse r, client.FindSubstitutes(req));
    ++q.tasks;
    if (answers != nullptr) answers->push_back(AnswerText(t, r));
    q.unknown_scene += r.unknown_scene_objects_size();
    for (const auto& s : t.scene) q.true_in_scenes += t.true_substitutes.count(s);
    for (const auto& m : r.substitutes()) q.true_returned += t.true_substitutes.count(m.object());
    q.returned += r.substitutes_size();
    if (r.substitutes().empty()) continue;
    ++q.answered;
    if (t.true_substitutes.count(r.substitutes(0).object())) {
      ++q.first_true;
    } else {
      ++q.first_false;
    }
  }
  return q;
}

// One inferred cell the server serves.
struct ServedCell {
  CellKey cell;
  double score = 0;
  int64_t model_version = 0;
};

// Every inferred affordance the server serves for `objects` (GetAffordances, inferred
// included; objects it does not know have none): by default those likely to hold (>= 0.5),
// with `min_score` the candidates from there on too.
absl::StatusOr<std::vector<ServedCell>> CollectServed(roar::Client& client,
                                                      const std::vector<std::string>& objects,
                                                      std::optional<double> min_score = {}) {
  std::vector<ServedCell> out;
  for (const auto& o : objects) {
    v1::GetAffordancesRequest req;
    req.set_object(o);
    req.set_include_inferred(true);
    if (min_score) req.set_min_score(*min_score);
    auto r = client.GetAffordances(req);
    if (absl::IsNotFound(r.status())) continue;
    if (!r.ok()) return r.status();
    for (const auto& a : r->affordances()) {
      if (a.provenance() != v1::PROVENANCE_INFERRED) continue;
      out.push_back(ServedCell{{o, a.action(), a.role()}, a.score(), a.model_version()});
    }
  }
  return out;
}

// Waits until every inferred affordance served comes from model `version` (0: none is
// served), and some does if the model stored predictions: the read model swapped it in.
absl::Status WaitServed(roar::Client& client, const std::vector<std::string>& objects,
                        int64_t version, uint64_t predictions) {
  const auto start = Clock::now();
  while (true) {
    ROAR_ASSIGN_OR_RETURN(std::vector<ServedCell> served, CollectServed(client, objects));
    const bool only = std::all_of(served.begin(), served.end(),
                                  [&](const ServedCell& c) { return c.model_version == version; });
    if (only && (version == 0 || predictions == 0 || !served.empty())) return absl::OkStatus();
    if (Seconds(start) > 60) {
      return absl::DeadlineExceededError(
          absl::StrCat("the read model did not serve model ", version, " within 60 s"));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

// The calibration of the served predictions against a ground truth.
struct Calibration {
  size_t cells = 0;       // inferred cells served
  size_t true_cells = 0;  // of them true
  size_t withheld = 0;    // cells withheld from the import
  size_t withheld_served = 0;
  double ece = 0;
  // 10 equal-width bins of the score: cells, mean score, share true.
  struct Bin {
    size_t n = 0;
    double mean_p = 0, rate = 0;
  };
  std::vector<Bin> bins = std::vector<Bin>(10);
};

// ECE = sum_b (n_b / N) |mean p_b - rate_b| over 10 equal-width score bins; truth = the cell
// is in the ground truth. Every inferred cell is one that was not imported (a fact wins).
Calibration Calibrate(const std::vector<ServedCell>& served, const std::set<CellKey>& truth,
                      const std::set<CellKey>& withheld) {
  Calibration c;
  c.cells = served.size();
  c.withheld = withheld.size();
  std::vector<double> sum_p(10), sum_true(10);
  for (const ServedCell& s : served) {
    const bool t = truth.count(s.cell) > 0;
    const size_t b = std::min<size_t>(9, static_cast<size_t>(s.score * 10));
    ++c.bins[b].n;
    sum_p[b] += s.score;
    sum_true[b] += t;
    c.true_cells += t;
    c.withheld_served += withheld.count(s.cell);
  }
  for (size_t b = 0; b < 10; ++b) {
    auto& bin = c.bins[b];
    if (bin.n == 0) continue;
    bin.mean_p = sum_p[b] / bin.n;
    bin.rate = sum_true[b] / bin.n;
    c.ece += double(bin.n) / c.cells * std::abs(bin.mean_p - bin.rate);
  }
  return c;
}

// A training job and what it left the server serving.
struct Training {
  std::string learner;
  v1::Job job;
  v1::Model model;   // the model the job stored (version 0: none)
  v1::Model served;  // the active model afterwards (version 0: none)
  double seconds = 0;
  // "promoted: reason", "not promoted: reason" or "job failed: error".
  std::string Outcome() const {
    if (job.state() != v1::JOB_STATE_SUCCEEDED) {
      return absl::StrCat("job ", v1::JobState_Name(job.state()), ": ", job.error());
    }
    const bool promoted = model.status() == "promoted" || model.active();
    return absl::StrCat(promoted ? "promoted" : "not promoted", ": ", model.reason());
  }
};

// The active model in ListModels (version 0: none) and the one of `version`.
absl::Status FindModels(roar::Client& client, int64_t version, v1::Model* model,
                        v1::Model* active) {
  ROAR_ASSIGN_OR_RETURN(v1::ListModelsResponse models, client.ListModels());
  *model = v1::Model();
  *active = v1::Model();
  for (const auto& m : models.models()) {
    if (m.version() == version) *model = m;
    if (m.active()) *active = m;
  }
  return absl::OkStatus();
}

// Runs one training job of `learner` with its default parameters and waits for it and for
// the read model to serve whatever model is active afterwards. A failed job is an outcome,
// not an error.
absl::StatusOr<Training> Train(roar::Client& client, const std::string& learner,
                               const std::string& what, const std::vector<std::string>& objects) {
  Training t;
  t.learner = learner;
  v1::StartTrainingRequest req;
  req.set_learner(learner);
  ROAR_ASSIGN_OR_RETURN(v1::StartTrainingResponse started, client.StartTraining(req));
  const auto start = Clock::now();
  double shown = -1;
  while (true) {
    ROAR_ASSIGN_OR_RETURN(t.job, client.GetJob(started.job_id()));
    if (t.job.progress() >= shown + 0.25) {
      shown = t.job.progress();
      std::cerr << what << ": " << learner << " job " << t.job.id() << " "
                << v1::JobState_Name(t.job.state()) << " "
                << static_cast<int>(100 * t.job.progress()) << " % (" << Seconds(start) << " s)\n";
    }
    if (t.job.state() != v1::JOB_STATE_QUEUED && t.job.state() != v1::JOB_STATE_RUNNING) break;
    if (Seconds(start) > 1800) {
      (void)client.CancelJob(started.job_id());
      return absl::DeadlineExceededError(learner + " training ran for 30 minutes");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  t.seconds = Seconds(start);
  ROAR_RETURN_IF_ERROR(FindModels(client, t.job.model_version(), &t.model, &t.served));
  std::cerr << what << ": " << learner << " " << t.Outcome() << " (" << t.seconds << " s)\n";
  ROAR_RETURN_IF_ERROR(
      WaitServed(client, objects, t.served.version(), t.served.prediction_count()));
  return t;
}

// One row of a results table.
struct Row {
  std::string name;
  std::string served;  // "-" or "v3 (ha)"
  Quality quality;
  std::optional<Calibration> calibration;  // with a ground truth and inferred knowledge
  size_t served_cells = 0;
  std::vector<std::string> answers;  // per task, when the knowledge keeps them
};

std::string ModelName(const v1::Model& m) {
  return m.version() == 0 ? "none" : absl::StrCat("v", m.version(), " (", m.learner(), ")");
}

// The held-out metrics a model carries, sorted by name.
std::string MetricsText(const v1::Model& m) {
  std::map<std::string, double> sorted(m.metrics().begin(), m.metrics().end());
  std::vector<std::string> parts;
  for (const auto& [k, v] : sorted) parts.push_back(absl::StrFormat("%s %.4g", k, v));
  return parts.empty() ? "-" : absl::StrJoin(parts, ", ");
}

// The knowledge a campaign measures: tasks, the objects whose served predictions count,
// and (THOR_U) the ground truth for their calibration.
struct Knowledge {
  std::string what;
  std::vector<Task> tasks;
  std::vector<std::string> objects;
  const std::set<CellKey>* truth = nullptr;
  std::set<CellKey> withheld;
  bool keep_answers = false;  // list every answer in the report (a few tasks only)
};

// What a campaign found: rows known-only, ha, mmr (and mmr activated by hand when the
// server did not promote it), and the trainings.
struct Campaign {
  std::vector<Row> rows;
  std::vector<Training> trainings;
};

absl::StatusOr<Row> Measure(roar::Client& client, const Knowledge& k, const std::string& name,
                            bool include_inferred,
                            std::optional<double> min_inferred_score = {}) {
  Row row;
  row.name = name;
  ROAR_ASSIGN_OR_RETURN(row.quality,
                        RunTasks(client, k.tasks, include_inferred, min_inferred_score,
                                 k.keep_answers ? &row.answers : nullptr));
  v1::Model model, active;
  ROAR_RETURN_IF_ERROR(FindModels(client, 0, &model, &active));
  row.served = include_inferred ? ModelName(active) : "- (known only)";
  if (include_inferred) {
    ROAR_ASSIGN_OR_RETURN(std::vector<ServedCell> served,
                          CollectServed(client, k.objects, min_inferred_score));
    row.served_cells = served.size();
    if (k.truth != nullptr) row.calibration = Calibrate(served, *k.truth, k.withheld);
  }
  return row;
}

// Known-only, then one ha job and its rows, then one mmr job and its rows: each measures
// what the server serves after its job, once as a default request (inferred predicates held
// from 0.5) and once admitting the candidates (`min_inferred_score = candidates`). If mmr is
// not promoted, a further row activates it by hand (ActivateModel, as
// `SELECT roar.activate_model(N)`), labelled so.
absl::StatusOr<Campaign> RunCampaign(roar::Client& client, const Knowledge& k,
                                     double candidates) {
  const std::string with_candidates = absl::StrFormat(", candidates >= %g", candidates);
  Campaign c;
  std::cerr << k.what << ": " << k.tasks.size() << " tasks, known-only\n";
  ROAR_ASSIGN_OR_RETURN(Row known, Measure(client, k, "known-only", false));
  c.rows.push_back(std::move(known));
  for (const char* learner : {"ha", "mmr"}) {
    ROAR_ASSIGN_OR_RETURN(Training t, Train(client, learner, k.what, k.objects));
    ROAR_ASSIGN_OR_RETURN(Row row, Measure(client, k, learner, true));
    c.rows.push_back(std::move(row));
    ROAR_ASSIGN_OR_RETURN(Row wide, Measure(client, k, std::string(learner) + with_candidates, true, candidates));
    c.rows.push_back(std::move(wide));
    const bool stored = t.model.version() != 0;
    const bool serves_it = stored && t.served.version() == t.model.version();
    c.trainings.push_back(t);
    if (stored && !serves_it && std::string(learner) == "mmr" && !t.model.predictions_pruned()) {
      std::cerr << k.what << ": activating " << ModelName(t.model) << " by hand\n";
      ROAR_ASSIGN_OR_RETURN(v1::Model activated, client.ActivateModel(t.model.version()));
      ROAR_RETURN_IF_ERROR(
          WaitServed(client, k.objects, activated.version(), activated.prediction_count()));
      ROAR_ASSIGN_OR_RETURN(Row hand, Measure(client, k, "mmr, activated by hand", true));
      c.rows.push_back(std::move(hand));
      ROAR_ASSIGN_OR_RETURN(Row hand_wide, Measure(client, k, "mmr, activated by hand" + with_candidates,
                                                   true, candidates));
      c.rows.push_back(std::move(hand_wide));
    }
  }
  return c;
}

// Starts a server on a free loopback port over its own embedded cluster in `dir` (wiped
// first) that trains only when asked: `--learners off` would refuse StartTraining too, so
// learning is on (`--learners both`) with both schedules off (`--retrain-after-observations 0
// --retrain-after 0`).
absl::StatusOr<std::unique_ptr<roar::server::Server>> StartServer(const std::string& dir,
                                                                   double candidates) {
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir, ec);
  roar::server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.data_dir = dir;
  o.durable = false;
  o.learning.learners = {"ha", "mmr"};
  o.learning.prediction_min_score = std::min(o.learning.prediction_min_score, candidates);
  o.learning.retrain_after_observations = 0;
  o.learning.retrain_after = std::chrono::seconds(0);
  return roar::server::Server::Start(std::move(o));
}

// Waits until the read model shows `want[o]` known cells for every object o.
absl::Status WaitKnown(roar::Client& client, const std::map<std::string, int>& want) {
  const auto start = Clock::now();
  for (const auto& [object, n] : want) {
    while (true) {
      auto r = client.GetAffordances(object, /*known_only=*/true);
      if (r.ok() && r->affordances_size() == n) break;
      if (!r.ok() && !absl::IsNotFound(r.status())) return r.status();
      if (Seconds(start) > 60) {
        return absl::DeadlineExceededError("imported knowledge not served within 60 s");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  return absl::OkStatus();
}

// Defines every THOR_U column's predicate, imports the cells not withheld as score-1
// observations (source import) and waits until the server serves them and the predicates.
absl::Status ImportThor(roar::Client& client, const GroundTruth& gt,
                        const std::vector<bool>& withheld) {
  for (const auto& [column, name] : gt.predicates) {
    v1::DefinePredicateRequest req;
    req.mutable_predicate()->set_action(column.first);
    req.mutable_predicate()->set_role(column.second);
    req.mutable_predicate()->set_name(name);
    if (auto r = client.DefinePredicate(req); !r.ok()) return r.status();
  }
  v1::ObserveRequest req;
  std::map<std::string, int> known;
  for (size_t i = 0; i < gt.cells.size(); ++i) {
    if (withheld[i]) continue;
    const auto& [head, relation, tail] = gt.cells[i];
    auto* o = req.add_observations();
    o->set_object(head);
    o->set_action(relation);
    o->set_role(tail);
    o->set_score(1);
    o->set_source(v1::SOURCE_IMPORT);
    ++known[head];
  }
  if (auto r = client.Observe(req); !r.ok()) return r.status();
  ROAR_RETURN_IF_ERROR(WaitKnown(client, known));
  // The snapshot resolves predicates too: a FindObjects per predicate is accepted.
  const auto start = Clock::now();
  for (const auto& [column, name] : gt.predicates) {
    v1::FindObjectsRequest fo;
    fo.add_predicates(name);
    fo.set_limit(1);
    while (true) {
      auto r = client.FindObjects(fo);
      if (r.ok()) break;
      if (!absl::IsInvalidArgument(r.status()) || Seconds(start) > 60) return r.status();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  return absl::OkStatus();
}

// Imports a scenario's knowledge.csv (header object,action,preposition,predicate,score,source)
// as `roar import` stores it; errors name the file and line. Returns the objects.
absl::StatusOr<std::vector<std::string>> ImportScenario(roar::Client& client,
                                                        const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError("cannot read " + path);
  std::string line;
  ReadLine(in, line);
  std::vector<std::string> header = absl::StrSplit(line, ',');
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
  for (const char* name : {"object", "action", "preposition", "score"}) {
    if (!col.count(name)) return absl::InvalidArgumentError(path + ":1: no column " + name);
  }
  v1::ObserveRequest req;
  std::map<std::string, int> known;
  std::set<std::pair<std::string, std::string>> cells;
  for (int number = 2; ReadLine(in, line); ++number) {
    if (line.empty()) continue;
    std::vector<std::string> f = absl::StrSplit(line, ',');
    if (f.size() != header.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", number, ": expected ", header.size(), " fields"));
    }
    auto* o = req.add_observations();
    o->set_object(f[col["object"]]);
    o->set_action(f[col["action"]]);
    o->set_role(f[col["preposition"]]);
    if (col.count("predicate")) o->set_predicate(f[col["predicate"]]);
    char* end = nullptr;
    const double score = std::strtod(f[col["score"]].c_str(), &end);
    if (end == f[col["score"]].c_str() || *end != '\0') {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", number, ": score '", f[col["score"]], "' is not a number"));
    }
    o->set_score(score);
    const bool domain = col.count("source") && f[col["source"]] == "domain";
    o->set_source(domain ? v1::SOURCE_DOMAIN : v1::SOURCE_IMPORT);
    if (cells.insert({o->object(), o->action() + "\n" + o->role()}).second) ++known[o->object()];
  }
  if (auto r = client.Observe(req); !r.ok()) return r.status();
  ROAR_RETURN_IF_ERROR(WaitKnown(client, known));
  std::vector<std::string> objects;
  for (const auto& [o, n] : known) objects.push_back(o);
  return objects;
}

// The paper's salad cases: the missing object, the scene, its true substitutes.
std::vector<Task> SaladTasks() {
  return {
      Task{"cucumber",
           {},
           {"banana", "board", "knife", "bowl", "spoon", "dressing", "bottle", "table"},
           {"banana"}},
      Task{"spoon",
           {},
           {"cucumber", "board", "knife", "bowl", "dressing", "bottle", "table"},
           {"knife"}},
      Task{"knife", {}, {"cucumber", "board", "bowl", "spoon", "dressing", "bottle", "table"}, {}},
  };
}

Json RowJson(const Row& r, const Row& known) {
  const Quality& q = r.quality;
  Json j = {
      {"configuration", r.name},
      {"served_model", r.served},
      {"tasks", q.tasks},
      {"answered", q.answered},
      {"precision_at_1", q.Precision()},
      {"precision_at_1_of_answered", q.answered ? double(q.first_true) / q.answered : 0.0},
      {"recall", q.Recall()},
      {"recall_ratio", known.quality.Recall() > 0 ? q.Recall() / known.quality.Recall() : 0.0},
      {"false_substitution_rate", q.FalseRate()},
      {"false_rate_points_vs_known_only", 100 * (q.FalseRate() - known.quality.FalseRate())},
      {"substitutes_per_task", q.tasks ? double(q.returned) / q.tasks : 0.0},
      {"false_substitutes_returned", q.returned - q.true_returned},
      {"unknown_scene_objects", q.unknown_scene},
      {"served_inferred_cells", r.served_cells}};
  if (!r.answers.empty()) j["answers"] = r.answers;
  if (r.calibration) {
    const Calibration& c = *r.calibration;
    Json bins = Json::array();
    for (size_t b = 0; b < c.bins.size(); ++b) {
      bins.push_back({{"from", b / 10.0},
                      {"n", c.bins[b].n},
                      {"mean_score", c.bins[b].mean_p},
                      {"share_true", c.bins[b].rate}});
    }
    j["calibration"] = {{"ece", c.ece},
                        {"cells", c.cells},
                        {"precision", c.cells ? double(c.true_cells) / c.cells : 0.0},
                        {"withheld_cells", c.withheld},
                        {"withheld_cells_served", c.withheld_served},
                        {"bins", bins}};
  }
  return j;
}

Json TrainingJson(const Training& t) {
  Json metrics = Json::object();
  std::map<std::string, double> sorted(t.model.metrics().begin(), t.model.metrics().end());
  for (const auto& [k, v] : sorted) metrics[k] = v;
  return {{"learner", t.learner},
          {"job", t.job.id()},
          {"state", v1::JobState_Name(t.job.state())},
          {"error", t.job.error()},
          {"seconds", t.seconds},
          {"model_version", t.model.version()},
          {"status", t.model.status()},
          {"reason", t.model.reason()},
          {"training_size", t.model.training_size()},
          {"prediction_count", t.model.prediction_count()},
          {"metrics", metrics},
          {"served_after", ModelName(t.served)}};
}

void PrintTable(const std::string& title, const Campaign& c, bool calibration) {
  const Row& known = c.rows.front();
  std::printf("\n%s\n\n", title.c_str());
  std::printf(
      "| configuration | model served | precision@1 | recall | recall ÷ known-only | "
      "false-substitution rate | Δ vs known-only (points) | ECE served | served inferred "
      "cells (precision) | answered | substitutes/task | of them wrong/task |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : c.rows) {
    const Quality& q = r.quality;
    const bool base = &r == &known;
    std::string ece = "-", cells = base ? "-" : std::to_string(r.served_cells);
    if (calibration && r.calibration) {
      const Calibration& cal = *r.calibration;
      ece = cal.cells ? absl::StrFormat("%.3f", cal.ece) : "- (none served)";
      cells = absl::StrFormat("%zu (%.3f)", cal.cells,
                              cal.cells ? double(cal.true_cells) / cal.cells : 0.0);
    }
    const double ratio = known.quality.Recall() > 0 ? q.Recall() / known.quality.Recall() : 0;
    std::printf(
        "| %s | %s | %.3f | %.3f | %s | %.3f | %s | %s | %s | %d/%d | %.2f | %.2f |\n",
        r.name.c_str(), r.served.c_str(), q.Precision(), q.Recall(),
        base ? "1.00" : absl::StrFormat("%.2f", ratio).c_str(), q.FalseRate(),
        base ? "-"
             : absl::StrFormat("%+.1f", 100 * (q.FalseRate() - known.quality.FalseRate())).c_str(),
        ece.c_str(), cells.c_str(), q.answered, q.tasks,
        q.tasks ? double(q.returned) / q.tasks : 0.0,
        q.tasks ? double(q.returned - q.true_returned) / q.tasks : 0.0);
  }
  std::printf(
      "\n| job | state | seconds | model | status | reason | training cells | "
      "predictions | held-out metrics | served afterwards |\n");
  std::printf("|---|---|---:|---|---|---|---:|---:|---|---|\n");
  for (const Training& t : c.trainings) {
    std::printf("| %s %s | %s | %.1f | %s | %s | %s | %llu | %llu | %s | %s |\n", t.learner.c_str(),
                t.job.id().c_str(), v1::JobState_Name(t.job.state()).c_str(), t.seconds,
                ModelName(t.model).c_str(), t.model.status().c_str(),
                (t.job.error().empty() ? t.model.reason() : t.job.error()).c_str(),
                static_cast<unsigned long long>(t.model.training_size()),
                static_cast<unsigned long long>(t.model.prediction_count()),
                MetricsText(t.model).c_str(), ModelName(t.served).c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = ROAR_SOURCE_DIR "/tests/data/robocse-thor-u";
  std::string scenario = ROAR_SOURCE_DIR "/robot/scenarios/salad";
  std::string dir = "/tmp/roar-bench-substitution-quality";
  int tasks = 300, seed = 1;
  double withheld_share = 0.3;
  double candidates = roar::server::ServerOptions{}.learning.prediction_min_score;
  bool json = false;
  roar::cli::ArgParser args(
      "roar-bench-substitution-quality", "[options]",
      "Measures the quality of FindSubstitutes end to end through a running server (its own\n"
      "embedded PostgreSQL, loopback gRPC, no scheduled training): substitution tasks from\n"
      "the RoboCSE THOR_U ground truth with a share of the cells withheld from ROAR, answered\n"
      "known-only, then with the ha model and the mmr model the server trains and serves\n"
      "(one job each, default parameters); precision@1, recall of true substitutes, the\n"
      "false-substitution rate, and the calibration (ECE) of the served predictions on the\n"
      "withheld cells; then the paper's salad cases after training on the salad knowledge.");
  args.Option("data", &data, "DIR", "the THOR_U data (gt.csv: every true head,relation,tail)")
      .Option("scenario", &scenario, "DIR", "the salad scenario (knowledge.csv)")
      .Option("dir", &dir, "DIR", "where the embedded clusters live (wiped first)")
      .Option("tasks", &tasks, "N", "substitution tasks on THOR_U")
      .Option("withheld", &withheld_share, "X", "share of the THOR_U cells withheld from ROAR")
      .Option("seed", &seed, "N", "seed of the withheld cells and the tasks")
      .Option("candidates", &candidates, "P",
              "the min_inferred_score of the rows with candidates (default: the server's "
              "--prediction-min-score)")
      .Flag("json", &json, "print the results as JSON");
  if (auto code = args.ParseMain(argc, argv)) return *code;
  if (tasks < 1 || !(withheld_share >= 0 && withheld_share < 1) ||
      !(candidates >= 0 && candidates <= 1)) {
    std::cerr << "roar-bench-substitution-quality: --tasks must be >= 1, --withheld in [0, 1) "
                 "and --candidates in [0, 1]\n";
    return roar::cli::kExitUsage;
  }
  auto fail = [](const std::string& what, const absl::Status& s) {
    std::cerr << "roar-bench-substitution-quality: " << what << ": " << s << "\n";
    return roar::cli::kExitFailure;
  };
  const auto run_start = Clock::now();

  // THOR_U: withheld cells, tasks, one server.
  auto gt = LoadGroundTruth(data + "/gt.csv");
  if (!gt.ok()) return fail("reading the ground truth", gt.status());
  std::mt19937 rng(static_cast<uint32_t>(seed));
  std::vector<size_t> order(gt->cells.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<bool> withheld(gt->cells.size(), false);
  Knowledge thor;
  thor.what = "thor_u";
  thor.truth = &gt->truth;
  const size_t n_withheld = static_cast<size_t>(std::lround(withheld_share * gt->cells.size()));
  for (size_t i = 0; i < n_withheld; ++i) {
    withheld[order[i]] = true;
    thor.withheld.insert(gt->cells[order[i]]);
  }
  thor.tasks = MakeTasks(*gt, tasks, rng);
  for (const auto& [head, cells] : gt->cells_of) thor.objects.push_back(head);
  if (thor.tasks.empty()) return fail("building tasks", absl::NotFoundError("no task found"));

  std::cerr << "thor_u: starting a server, importing " << gt->cells.size() - n_withheld << " of "
            << gt->cells.size() << " cells (" << n_withheld << " withheld), "
            << gt->predicates.size() << " predicates\n";
  Campaign thor_result;
  {
    auto server = StartServer(dir + "/thor_u", candidates);
    if (!server.ok()) return fail("starting the server", server.status());
    roar::Client client(roar::ClientOptions{.address = (*server)->address()});
    if (auto s = ImportThor(client, *gt, withheld); !s.ok()) return fail("importing THOR_U", s);
    auto c = RunCampaign(client, thor, candidates);
    if (!c.ok()) return fail("THOR_U", c.status());
    thor_result = std::move(*c);
    (*server)->Shutdown();
  }

  // The salad: its knowledge, ha then mmr, the paper's three cases.
  std::cerr << "salad: starting a server, importing " << scenario << "/knowledge.csv\n";
  Campaign salad_result;
  {
    auto server = StartServer(dir + "/salad", candidates);
    if (!server.ok()) return fail("starting the salad server", server.status());
    roar::Client client(roar::ClientOptions{.address = (*server)->address()});
    auto objects = ImportScenario(client, scenario + "/knowledge.csv");
    if (!objects.ok()) return fail("importing the salad knowledge", objects.status());
    Knowledge salad;
    salad.what = "salad";
    salad.tasks = SaladTasks();
    salad.objects = *objects;
    salad.keep_answers = true;
    auto c = RunCampaign(client, salad, candidates);
    if (!c.ok()) return fail("salad", c.status());
    salad_result = std::move(*c);
    (*server)->Shutdown();
  }
  const double run_s = Seconds(run_start);

  // Targets: with predictions, recall >= 1.5x known-only's, the false-substitution rate
  // within 2 points of known-only's, ECE of the served predictions <= 0.05.
  struct Verdict {
    std::string row;
    bool recall, false_rate, ece;
    bool has_ece;
  };
  std::vector<Verdict> verdicts;
  const Row& known = thor_result.rows.front();
  for (size_t i = 1; i < thor_result.rows.size(); ++i) {
    const Row& r = thor_result.rows[i];
    const bool has_ece = r.calibration && r.calibration->cells > 0;
    verdicts.push_back({r.name, r.quality.Recall() >= 1.5 * known.quality.Recall(),
                        r.quality.FalseRate() <= known.quality.FalseRate() + 0.02 + 1e-12,
                        has_ece && r.calibration->ece <= 0.05, has_ece});
  }
  std::vector<std::pair<std::string, int>> salad_false;
  for (const Row& r : salad_result.rows) salad_false.emplace_back(r.name, r.quality.first_false);

  if (json) {
    Json out;
    out["parameters"] = {{"tasks", thor.tasks.size()},
                         {"withheld", withheld_share},
                         {"seed", seed},
                         {"cells", gt->cells.size()},
                         {"withheld_cells", n_withheld},
                         {"predicates", gt->predicates.size()}};
    for (const auto& [name, c] : {std::pair<const char*, const Campaign*>{"thor_u", &thor_result},
                                  {"salad", &salad_result}}) {
      Json rows = Json::array(), trainings = Json::array();
      for (const Row& r : c->rows) rows.push_back(RowJson(r, c->rows.front()));
      for (const Training& t : c->trainings) trainings.push_back(TrainingJson(t));
      out[name] = {{"rows", rows}, {"trainings", trainings}};
    }
    Json targets = Json::array();
    for (const Verdict& v : verdicts) {
      targets.push_back({{"configuration", v.row},
                         {"recall_at_least_1_5x_known_only", v.recall},
                         {"false_rate_within_2_points", v.false_rate},
                         {"ece_at_most_0_05", v.has_ece ? Json(v.ece) : Json(nullptr)}});
    }
    out["targets"] = targets;
    Json sf = Json::object();
    for (const auto& [name, n] : salad_false) sf[name] = n;
    out["salad_false_substitutions"] = sf;
    out["seconds"] = run_s;
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    PrintTable(absl::StrFormat(
                   "THOR_U: %zu tasks, %zu of %zu cells withheld (seed %d); precision@1 and the "
                   "false-substitution rate over all tasks",
                   thor.tasks.size(), n_withheld, gt->cells.size(), seed),
               thor_result, true);
    for (const Row& r : thor_result.rows) {
      if (!r.calibration) continue;
      std::printf(
          "\n%s: withheld cells served as inferred: %zu of %zu; reliability (score bin: "
          "cells, mean score, share true):",
          r.name.c_str(), r.calibration->withheld_served, r.calibration->withheld);
      for (size_t b = 0; b < 10; ++b) {
        const auto& bin = r.calibration->bins[b];
        if (bin.n)
          std::printf(" [%.1f,%.1f): %zu, %.3f, %.3f;", b / 10.0, (b + 1) / 10.0, bin.n, bin.mean_p,
                      bin.rate);
      }
      std::printf("\n");
    }
    PrintTable("Salad: the paper's three cases (true substitutes banana, knife, none)",
               salad_result, false);
    std::printf("\n");
    for (const Row& r : salad_result.rows) {
      std::printf("- %s (%s): %s\n", r.name.c_str(), r.served.c_str(),
                  absl::StrJoin(r.answers, "; ").c_str());
    }
    std::printf("\nTargets (THOR_U, against known-only):\n");
    for (const Verdict& v : verdicts) {
      std::printf(
          "- %s: recall >= 1.5x known-only: %s; false-substitution rate within 2 points: "
          "%s; ECE <= 0.05: %s\n",
          v.row.c_str(), v.recall ? "met" : "not met", v.false_rate ? "met" : "not met",
          v.has_ece ? (v.ece ? "met" : "not met") : "not measurable (nothing served)");
    }
    std::printf("Salad, 0 false substitutions expected:");
    for (const auto& [name, n] : salad_false) {
      std::printf(" %s %d (%s);", name.c_str(), n, n == 0 ? "met" : "not met");
    }
    std::printf("\nRun time %.1f s.\n", run_s);
  }
  return 0;
}
