// roar-bench-salad: the paper's salad experiments 1-3 executed end to end on the simulated arm
// against a real server (embedded PostgreSQL): wall time of each experiment's execution against
// its simulated time (snapshots off), and the frames per second of the offscreen renderer
// (OSMesa). Prints Markdown tables (results in RESULTS.md).
#include <time.h>

#include <algorithm>
#include <chrono>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/exec/action_library.h"
#include "roar/exec/arm.h"
#include "roar/robot/plan_execution.h"
#include "roar/robot/substitution.h"
#include "scenario_util.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace robot = roar::robot;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

double CpuNow(clockid_t clock = CLOCK_PROCESS_CPUTIME_ID) {
  timespec ts;
  clock_gettime(clock, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// What the steps of one action cost over the experiments run one after another.
struct ActionCost {
  int steps = 0;
  double sim = 0, cpu = 0, physics = 0;
  long control_steps = 0;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

std::string F(double v, int d = 2) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(d) << v;
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario = ROAR_SOURCE_DIR "/robot/scenarios/salad";
  std::string dir = "/tmp/roar-bench-salad";
  int runs = 1, frames = 30;
  bool side_by_side = true;
  roar::cli::ArgParser args("roar-bench-salad", "[options]",
                            "Executes the salad experiments 1-3 on the simulated arm against a "
                            "real server and times them; times the offscreen renderer.");
  args.Option("scenario", &scenario, "DIR", "the salad scenario (domain, problem, scenes)")
      .Option("dir", &dir, "DIR", "the embedded cluster's directory (wiped first)")
      .Option("runs", &runs, "N", "runs of each experiment (the median is reported)")
      .Option("frames", &frames, "N", "frames rendered for the renderer's rate (0: skip)")
      .Flag("side-by-side", &side_by_side, "also run the three at once, one thread each");
  if (auto code = args.ParseMain(argc, argv)) return *code;
  auto server = roar::bench::StartServer(dir);
  if (!server.ok()) {
    std::cerr << server.status() << "\n";
    return 1;
  }
  roar::Client client(roar::ClientOptions{.address = (*server)->address(),
                                          .deadline = std::chrono::milliseconds(10000),
                                          .max_attempts = 4,
                                          .initial_backoff = std::chrono::milliseconds(50)});
  auto task = roar::bench::LoadScenarioTask(scenario);
  auto library = roar::exec::ActionLibrary::Load(roar::exec::ActionLibraryDirFromEnv());
  absl::Status setup = roar::bench::ImportKnowledge(client, scenario);
  if (setup.ok()) setup = task.ok() ? library.status() : task.status();
  if (!setup.ok()) {
    std::cerr << setup << "\n";
    return 1;
  }
  robot::SubstitutionOptions sub;
  sub.known_only = true;

  std::cout << "| experiment | plan (substitution) | steps done | simulated s | wall s | CPU s | "
               "real-time factor (sim/wall) |\n|---|---|---|---|---|---|---|\n";
  double total_wall = 0, total_sim = 0, total_cpu = 0;
  bool all_done = true;
  // Per action, from the first run of each experiment: each step's simulated time, the CPU time
  // of the executing thread since the step before (the first step's includes building the
  // world) and the arm's physics time.
  std::vector<std::pair<std::string, ActionCost>> actions;
  robot::PlanExecutionOptions options;
  double step_cpu0 = 0;
  roar::exec::ArmTimings step_t0;
  bool first_run = true;
  options.on_start = [&](roar::exec::ArmBackend&) { step_t0 = {}; };
  options.on_step = [&](const robot::StepOutcome& o, roar::exec::ArmBackend& arm) {
    double cpu = CpuNow(CLOCK_THREAD_CPUTIME_ID);
    roar::exec::ArmTimings t = arm.timings();
    if (first_run) {
      auto it = std::find_if(actions.begin(), actions.end(),
                             [&](const auto& a) { return a.first == o.step.action; });
      if (it == actions.end()) it = actions.insert(actions.end(), {o.step.action, {}});
      ActionCost& c = it->second;
      ++c.steps;
      c.sim += o.simulated_seconds;
      c.cpu += cpu - step_cpu0;
      c.physics += t.physics - step_t0.physics;
      c.control_steps += t.control_steps - step_t0.control_steps;
    }
    step_cpu0 = cpu;
    step_t0 = t;
  };
  for (const char* e : {"experiment1", "experiment2", "experiment3"}) {
    auto scene = roar::exec::LoadScene(scenario + "/" + e + ".scene.json");
    if (!scene.ok()) {
      std::cerr << scene.status() << "\n";
      return 1;
    }
    std::vector<double> walls, sims, cpus;
    std::string what;
    size_t done = 0, steps = 0;
    for (int i = 0; i < std::max(1, runs); ++i) {
      auto planned = robot::PlanWithSubstitution(task->domain, task->affordances, task->problem,
                                                 *scene, client, sub);
      if (!planned.ok() || !planned->has_plan) {
        std::cerr << e << ": no plan\n";
        return 1;
      }
      what = planned->missing.empty()
                 ? "as planned"
                 : planned->substitutions[0].missing + " -> " + planned->substitutions[0].chosen;
      first_run = i == 0;
      double cpu0 = CpuNow();
      step_cpu0 = CpuNow(CLOCK_THREAD_CPUTIME_ID);
      auto t0 = Clock::now();
      auto r = robot::ExecutePlan(task->domain, task->affordances, planned->plan, *scene, *library,
                                  &client, options);
      double wall = Since(t0), cpu = CpuNow() - cpu0;
      if (!r.ok()) {
        std::cerr << e << ": " << r.status() << "\n";
        return 1;
      }
      all_done = all_done && r->completed;
      done = 0;
      for (const auto& s : r->steps) {
        done += s.report.status.ok() ? 1 : 0;
        if (!s.report.status.ok()) std::cerr << e << ": " << s.report.status << "\n";
      }
      steps = planned->plan.size();
      walls.push_back(wall);
      sims.push_back(r->simulated_seconds);
      cpus.push_back(cpu);
    }
    double wall = Median(walls), sim = Median(sims), cpu = Median(cpus);
    total_wall += wall;
    total_sim += sim;
    total_cpu += cpu;
    std::cout << "| " << e << " | " << what << " | " << done << "/" << steps << " | " << F(sim)
              << " | " << F(wall) << " | " << F(cpu) << " | " << F(sim / wall, 1) << " |\n";
  }
  std::cout << "| **three together** | | | " << F(total_sim) << " | **" << F(total_wall) << "** | "
            << F(total_cpu) << " | " << F(total_sim / total_wall, 1) << " |\n";
  // The three side by side, one thread each (the 2 cores shared): planned first, then executed
  // together, recording into ROAR concurrently.
  double parallel_wall = 0, parallel_cpu = 0;
  if (side_by_side) {
    std::vector<std::vector<roar::planner::PlanStep>> plans;
    std::vector<roar::exec::Scene> scenes;
    for (const char* e : {"experiment1", "experiment2", "experiment3"}) {
      auto scene = roar::exec::LoadScene(scenario + "/" + e + ".scene.json");
      auto planned = robot::PlanWithSubstitution(task->domain, task->affordances, task->problem,
                                                 *scene, client, sub);
      if (!planned.ok() || !planned->has_plan) return 1;
      plans.push_back(planned->plan);
      scenes.push_back(*scene);
    }
    std::vector<int> done(3, 0);
    double cpu0 = CpuNow();
    auto t0 = Clock::now();
    std::vector<std::thread> threads;
    for (int i = 0; i < 3; ++i) {
      threads.emplace_back([&, i] {
        auto r = robot::ExecutePlan(task->domain, task->affordances, plans[i], scenes[i], *library,
                                    &client);
        done[i] = r.ok() && r->completed ? 1 : 0;
      });
    }
    for (auto& t : threads) t.join();
    parallel_wall = Since(t0);
    parallel_cpu = CpuNow() - cpu0;
    all_done = all_done && done[0] && done[1] && done[2];
    std::cout << "| **three side by side** (3 threads) | | " << done[0] + done[1] + done[2]
              << "/3 experiments | " << F(total_sim) << " | **" << F(parallel_wall) << "** | "
              << F(parallel_cpu) << " | " << F(total_sim / parallel_wall, 1) << " |\n";
  }
  double best = side_by_side ? std::min(total_wall, parallel_wall) : total_wall;
  std::cout << "\ntarget: three experiments < 20 s wall: " << (best < 20 ? "met" : "NOT met")
            << " (" << F(best) << " s" << (all_done ? "" : "; a step failed") << ")\n";

  std::cout << "\n| action (experiments 1-3) | steps | simulated s | CPU s | control steps | "
               "physics us per control step (wall) |\n|---|---|---|---|---|---|\n";
  for (const auto& [name, c] : actions) {
    std::cout << "| " << name << " | " << c.steps << " | " << F(c.sim) << " | " << F(c.cpu) << " | "
              << c.control_steps << " | "
              << F(c.control_steps > 0 ? 1e6 * c.physics / c.control_steps : 0, 1) << " |\n";
  }

  if (frames > 0) {
    auto scene = roar::exec::LoadScene(scenario + "/experiment2.scene.json");
    auto arm = roar::exec::CreateArm("mujoco", *scene);
    if (!arm.ok()) {
      std::cerr << arm.status() << "\n";
      return 1;
    }
    auto first = (*arm)->Snapshot(roar::exec::CameraView{});  // context creation
    if (!first.ok()) {
      std::cerr << "renderer: " << first.status() << "\n";
      return 1;
    }
    auto t0 = Clock::now();
    for (int i = 0; i < frames; ++i) {
      auto img = (*arm)->Snapshot(roar::exec::CameraView{});
      if (!img.ok()) return 1;
    }
    double s = Since(t0);
    std::cout << "\n| renderer (OSMesa, software) | frame size | frames | ms per frame | fps |\n"
              << "|---|---|---|---|---|\n| experiment 2 scene | " << first->width << "x"
              << first->height << " | " << frames << " | " << F(1e3 * s / frames, 1) << " | "
              << F(frames / s, 1) << " |\n";
  }
  return all_done ? 0 : 1;
}
