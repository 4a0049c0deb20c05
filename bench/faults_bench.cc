// roar-bench-faults: the closed loop (roar::robot::RunTask) on the fault scenes of the salad
// scenario against a real server (embedded PostgreSQL): per scene and run, whether the goal
// holds at the end, the attempts, wall and simulated seconds; and, in the same run, the paper's
// experiments 1-3 through the closed loop next to the open-loop ExecutePlan they used before
// (the baseline), one after another, and then the three closed-loop runs side by side (one
// thread each, the cores shared, as the salad's target was first measured). Prints Markdown
// tables (results in RESULTS.md).
#include <time.h>

#include <algorithm>
#include <chrono>
#include <iomanip>
#include <iterator>
#include <iostream>
#include <sstream>
#include <thread>
#include <vector>

#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/exec/action_library.h"
#include "roar/robot/closed_loop.h"
#include "roar/robot/perception.h"
#include "roar/robot/plan_execution.h"
#include "roar/robot/substitution.h"
#include "scenario_util.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace robot = roar::robot;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

double CpuNow() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

std::string F(double v, int d = 2) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(d) << v;
  return o.str();
}

// A fault scene, whether the loop is expected to reach the goal, and the recovery expected.
struct FaultScene {
  const char* scene;
  bool recoverable;
  const char* expected;
};

constexpr FaultScene kScenes[] = {
    {"fault-out-of-reach", true, "cucumber unreachable before moving -> banana"},
    {"fault-out-of-reach-alone", false, "cucumber unreachable, no substitute: stop, no motion"},
    {"fault-floor", true, "cucumber on the floor (unreachable) -> banana"},
    {"fault-floor-alone", false, "cucumber on the floor, no substitute: stop, no motion"},
    {"fault-on-board", true, "cucumber already on the board: no pick_place"},
    {"fault-dressing-in-bowl", true, "dressing already in the bowl: no pour"},
    {"fault-blunt-knife", true, "knife does not cut (knife cutWith 0) -> cleaver"},
    {"fault-blunt-knife-alone", false, "knife does not cut, nothing else cuts: stop"},
    {"fault-slip", true, "grasp slips: retry"},
};

// The paper's experiments, timed one after another and side by side.
constexpr const char* kExperiments[] = {"experiment1", "experiment2", "experiment3"};

}  // namespace

int main(int argc, char** argv) {
  std::string scenario = ROAR_SOURCE_DIR "/robot/scenarios/salad";
  std::string dir = "/tmp/roar-bench-faults";
  std::string only;
  int runs = 1;
  bool experiments = true, faults = true;
  roar::cli::ArgParser args(
      "roar-bench-faults", "[options]",
      "Runs the closed loop on the salad scenario's fault scenes against a real server and "
      "reports per scene and run: goal reached, attempts, wall and simulated seconds; then the "
      "experiments 1-3 closed-loop next to open-loop. Outcomes are not recorded in ROAR, so "
      "every run starts from the same knowledge.");
  args.Option("scenario", &scenario, "DIR", "the salad scenario (domain, problem, scenes)")
      .Option("dir", &dir, "DIR", "the embedded cluster's directory (wiped first)")
      .Option("runs", &runs, "N", "runs of each fault scene")
      .Option("only", &only, "SCENE", "run only this fault scene (e.g. fault-slip)")
      .Flag("faults", &faults, "run the fault scenes")
      .Flag("experiments", &experiments, "also time experiments 1-3 closed- and open-loop");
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
  auto mapping = robot::LoadStateMapping(scenario + "/state.json", task->domain);
  if (!mapping.ok()) {
    std::cerr << mapping.status() << "\n";
    return 1;
  }
  robot::TaskOptions options;
  options.substitution.known_only = true;
  options.execution.record = false;
  auto run = [&](const std::string& name) -> absl::StatusOr<robot::TaskResult> {
    auto scene = roar::exec::LoadScene(scenario + "/" + name + ".scene.json");
    if (!scene.ok()) return scene.status();
    return robot::RunTask(task->domain, task->affordances, task->problem, *scene, *mapping,
                          *library, client, options);
  };

  bool targets = true;
  if (faults) {
    std::cout << "| fault scene | expected recovery | run | goal reached | attempts | steps run | "
                 "wall s | simulated s | account |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const FaultScene& f : kScenes) {
      if (!only.empty() && only != f.scene) continue;
      for (int i = 1; i <= std::max(1, runs); ++i) {
        auto t0 = Clock::now();
        auto r = run(f.scene);
        double wall = Since(t0);
        if (!r.ok()) {
          std::cerr << f.scene << ": " << r.status() << "\n";
          return 1;
        }
        size_t steps = 0;
        for (const auto& a : r->attempts) steps += a.steps.size();
        int attempts = static_cast<int>(r->attempts.size());
        bool ok = f.recoverable ? r->goal_holds : (!r->goal_holds && attempts <= 3);
        targets = targets && ok;
        std::cout << "| " << f.scene << " | " << f.expected << " | " << i << " | "
                  << (r->goal_holds ? "yes" : "no") << " | " << attempts << " | " << steps << " | "
                  << F(wall) << " | " << F(r->simulated_seconds) << " | " << r->account
                  << (ok ? "" : " **(target missed)**") << " |\n";
        std::cout.flush();
      }
    }
    std::cout
        << "\ntarget: every recoverable fault scene completes, no unrecoverable one runs more "
           "than 3 attempts: "
        << (targets ? "met" : "NOT met") << "\n";
  }

  if (experiments) {
    robot::SubstitutionOptions sub;
    sub.known_only = true;
    robot::PlanExecutionOptions open;
    open.record = false;
    double closed_total = 0, open_total = 0, closed_cpu_total = 0, open_cpu_total = 0;
    bool all = true;
    std::cout << "\n| experiment | closed loop: goal | attempts | wall s | CPU s | simulated s | "
                 "open loop (ExecutePlan): steps | wall s | CPU s | closed / open (wall, CPU) "
                 "|\n|---|---|---|---|---|---|---|---|---|---|\n";
    for (const char* e : kExperiments) {
      auto t0 = Clock::now();
      double cpu0 = CpuNow();
      auto r = run(e);
      double closed = Since(t0), closed_cpu = CpuNow() - cpu0;
      if (!r.ok()) {
        std::cerr << e << ": " << r.status() << "\n";
        return 1;
      }
      auto scene = roar::exec::LoadScene(scenario + "/" + e + ".scene.json");
      t0 = Clock::now();
      cpu0 = CpuNow();
      auto planned = robot::PlanWithSubstitution(task->domain, task->affordances, task->problem,
                                                 *scene, client, sub);
      if (!planned.ok() || !planned->has_plan) {
        std::cerr << e << ": no plan\n";
        return 1;
      }
      auto o = robot::ExecutePlan(task->domain, task->affordances, planned->plan, *scene, *library,
                                  &client, open);
      double open_wall = Since(t0), open_cpu = CpuNow() - cpu0;
      if (!o.ok()) {
        std::cerr << e << ": " << o.status() << "\n";
        return 1;
      }
      all = all && r->goal_holds && o->completed;
      closed_total += closed;
      open_total += open_wall;
      closed_cpu_total += closed_cpu;
      open_cpu_total += open_cpu;
      std::cout << "| " << e << " | " << (r->goal_holds ? "holds" : "false") << " | "
                << r->attempts.size() << " | " << F(closed) << " | " << F(closed_cpu) << " | "
                << F(r->simulated_seconds) << " | " << o->steps.size() << "/"
                << planned->plan.size() << " | " << F(open_wall) << " | " << F(open_cpu) << " | "
                << F(closed / open_wall) << ", " << F(closed_cpu / open_cpu) << " |\n";
    }
    std::cout << "| **three together** | | | **" << F(closed_total) << "** | "
              << F(closed_cpu_total) << " | | | " << F(open_total) << " | " << F(open_cpu_total)
              << " | " << F(closed_total / open_total) << ", "
              << F(closed_cpu_total / open_cpu_total) << " |\n";
    // The three closed-loop runs at once, one thread each (each its own simulation; the
    // client and the server shared).
    std::vector<absl::StatusOr<robot::TaskResult>> side(std::size(kExperiments),
                                                        absl::UnknownError("not run"));
    auto t0 = Clock::now();
    double cpu0 = CpuNow();
    {
      std::vector<std::thread> threads;
      for (size_t i = 0; i < side.size(); ++i) {
        threads.emplace_back([&, i] { side[i] = run(kExperiments[i]); });
      }
      for (auto& t : threads) t.join();
    }
    const double side_wall = Since(t0), side_cpu = CpuNow() - cpu0;
    bool side_all = true;
    for (const auto& r : side) side_all = side_all && r.ok() && r->goal_holds;
    std::cout << "| **three side by side** (closed loop, 3 threads) | "
              << (side_all ? "holds" : "false") << " | | **" << F(side_wall) << "** | "
              << F(side_cpu) << " | | | | | |\n";
    std::cout << "\ntarget: the three experiments < 20 s wall together (closed loop): side by "
                 "side "
              << (side_wall < 20 && side_all ? "met" : "NOT met") << " (" << F(side_wall)
              << " s); one after another " << (closed_total < 20 && all ? "met" : "NOT met")
              << " (" << F(closed_total) << " s)\n";
  }
  return targets ? 0 : 1;
}
