// roar-bench-substitution: end-to-end time of the salad experiments (ROAR's
// affordance facts over gRPC + planning + substitution + re-validation), next
// to planning alone with the same facts written into the problem; and
// substitution in a 200-object scene with ROAR holding 10,000 objects.
#include <algorithm>
#include <array>
#include <iostream>
#include <random>
#include <thread>

#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/planner/planner.h"
#include "roar/robot/substitution.h"
#include "scenario_util.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = roar::v1;
namespace robot = roar::robot;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

double P95(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, static_cast<size_t>(v.size() * 0.95))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario = ROAR_SOURCE_DIR "/robot/scenarios/salad";
  std::string dir = "/tmp/roar-bench-substitution";
  int runs = 30, objects = 10000, scene_size = 200;
  roar::cli::ArgParser args("roar-bench-substitution", "[options]",
                            "Times the salad experiments end to end against a real server, and "
                            "substitution in a large scene.");
  args.Option("scenario", &scenario, "DIR",
              "the salad scenario (domain, problem, scenes, knowledge)")
      .Option("dir", &dir, "DIR", "the embedded cluster's directory (wiped first)")
      .Option("runs", &runs, "N", "runs of each measurement")
      .Option("objects", &objects, "N", "extra objects ROAR holds for the large-scene case")
      .Option("scene", &scene_size, "N", "objects in the large scene");
  if (auto code = args.ParseMain(argc, argv)) return *code;
  auto server = roar::bench::StartServer(dir);
  if (!server.ok()) {
    std::cerr << server.status() << "\n";
    return 1;
  }
  roar::Client client(roar::ClientOptions{.address = (*server)->address()});
  // The scenario's knowledge (as `roar import` would store it).
  absl::Status imported = roar::bench::ImportKnowledge(client, scenario);
  auto task = roar::bench::LoadScenarioTask(scenario);
  if (!imported.ok() || !task.ok()) {
    std::cerr << (imported.ok() ? task.status() : imported) << "\n";
    return 1;
  }

  struct Row {
    std::string name;
    std::vector<double> total, fetch, plan, subst;
    std::string outcome;
  };
  std::vector<Row> rows;
  auto measure = [&](const std::string& name, const roar::exec::Scene& scene) {
    Row row;
    row.name = name;
    for (int i = 0; i < runs; ++i) {
      auto t0 = Clock::now();
      auto r = robot::PlanWithSubstitution(task->domain, task->affordances, task->problem, scene,
                                           client);
      double wall = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      if (!r.ok()) {
        std::cerr << r.status() << "\n";
        std::exit(1);
      }
      row.total.push_back(wall);
      row.fetch.push_back(r->fetch_seconds * 1e3);
      row.plan.push_back(r->plan_seconds * 1e3);
      row.subst.push_back(r->substitution_seconds * 1e3);
      row.outcome = r->has_plan ? (r->missing.empty() ? "plan, nothing missing"
                                                      : "plan, " + r->substitutions[0].missing +
                                                            " -> " + r->substitutions[0].chosen)
                                : "no plan (explained)";
    }
    rows.push_back(std::move(row));
  };
  for (const char* e : {"experiment1", "experiment2", "experiment3", "experiment4"}) {
    auto scene = roar::exec::LoadScene(scenario + "/" + e + ".scene.json");
    if (!scene.ok()) {
      std::cerr << scene.status() << "\n";
      return 1;
    }
    measure(e, *scene);
  }
  // Baseline: the planner alone on the problem with the experiment-1 facts
  // already in it (no server, no substitution).
  std::vector<double> planner_alone;
  {
    auto scene = roar::exec::LoadScene(scenario + "/experiment1.scene.json");
    auto r =
        robot::PlanWithSubstitution(task->domain, task->affordances, task->problem, *scene, client);
    for (int i = 0; i < runs; ++i) {
      auto t0 = Clock::now();
      auto solved = roar::planner::Solve(task->domain, r->problem);
      planner_alone.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      if (!solved.ok()) return 1;
    }
  }

  // ROAR holding `objects` more objects, each with a few of the scenario's
  // affordances; a large scene without the cucumber.
  std::cerr << "loading " << objects << " objects...\n";
  std::mt19937 rng(5);
  const std::vector<std::array<const char*, 3>> cols = {
      {"cut", "null", "cutObj"},  {"drop", "null", "dropObj"},  {"pick place", "null", "PPObj"},
      {"cut", "with", "cutWith"}, {"stir", "with", "stirWith"}, {"pour", "to", "pourTo"}};
  for (int start = 0; start < objects; start += 2000) {
    v1::ObserveRequest req;
    for (int o = start; o < std::min(objects, start + 2000); ++o) {
      for (const auto& c : cols) {
        if (rng() % 3 != 0) continue;
        auto* ob = req.add_observations();
        ob->set_object("thing" + std::to_string(o));
        ob->set_action(c[0]);
        ob->set_role(c[1]);
        ob->set_score(0.5 + (rng() % 50) / 100.0);
        ob->set_source(v1::SOURCE_IMPORT);
      }
    }
    if (auto r = client.Observe(req); !r.ok()) {
      std::cerr << r.status() << "\n";
      return 1;
    }
  }
  auto big = roar::exec::LoadScene(scenario + "/experiment2.scene.json");
  big->objects.erase(
      std::remove_if(big->objects.begin(), big->objects.end(),
                     [](const roar::exec::SceneObject& o) { return o.name == "banana"; }),
      big->objects.end());
  while (static_cast<int>(big->objects.size()) < scene_size) {
    big->objects.push_back(roar::exec::SceneObject{
        .name = "thing" + std::to_string(big->objects.size() * 37 % objects),
        .category = "thing",
        .pose = {},
        .attributes = {}});
  }
  while (!client.GetAffordances("thing" + std::to_string(objects - 1)).ok()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  measure(std::to_string(scene_size) + "-object scene, ROAR holding " +
              std::to_string(objects + 14) + " objects",
          *big);

  std::printf(
      "| case | outcome | end to end median ms | p95 ms | affordances (gRPC) ms | planning ms | "
      "substitution ms |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|\n");
  for (const auto& r : rows) {
    std::printf("| %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f |\n", r.name.c_str(),
                r.outcome.c_str(), Median(r.total), P95(r.total), Median(r.fetch), Median(r.plan),
                Median(r.subst));
  }
  std::printf(
      "| baseline: the planner alone, experiment 1 with its facts in the problem | plan | %.2f | "
      "%.2f | - | %.2f | - |\n",
      Median(planner_alone), P95(planner_alone), Median(planner_alone));
  return 0;
}
