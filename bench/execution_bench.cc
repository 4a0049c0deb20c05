// Execution benchmark: simulation real-time factor and control-step cost of the FSM executor on
// the MuJoCo arm (against the bare physics of an idle arm), and DMP fit and rollout times
// (against an unforced rollout). Prints a Markdown table; `--runs N` repeats each measurement.
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "roar/common/args.h"
#include "roar/exec/action_library.h"
#include "roar/exec/arm.h"
#include "roar/exec/dmp.h"
#include "roar/exec/executor.h"

namespace {

using namespace roar::exec;  // NOLINT: a program, not a header
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// CPU seconds of this thread: unlike wall time, not inflated by other processes on the machine.
double CpuNow() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

struct Row {
  std::string what;
  double sim = 0, wall = 0, cpu = 0;
  long steps = 0;
  ArmTimings t;
};

void PrintRow(const Row& r) {
  double per = r.steps > 0 ? 1e6 / r.steps : 0;
  double other = r.wall - r.t.physics - r.t.ik - r.t.contacts;
  std::printf("| %s | %.2f | %.3f | %.0f | %.0f | %.1f | %.1f | %.2f | %.1f | %.1f |\n",
              r.what.c_str(), r.sim, r.wall, r.sim / r.wall, r.sim / r.cpu, r.wall * per,
              r.t.physics * per, r.t.ik * per, r.t.contacts * per, other * per);
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 3;
  roar::cli::ArgParser p("roar_bench_execution", "[--runs N]",
                         "Benchmarks the executor on the MuJoCo arm and the DMPs.");
  p.Option("runs", &runs, "N", "repetitions of each measurement");
  if (auto exit_code = p.ParseMain(argc, argv)) return *exit_code;
  auto library = ActionLibrary::Load();
  if (!library.ok()) {
    std::cerr << library.status() << "\n";
    return 1;
  }
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"pick_place.scene.json", "pick_place(cucumber,hand,table,board)"},
      {"cut.scene.json", "cut(cucumber,knife,board)"},
      {"stir.scene.json", "stir(bowl,spoon)"}};

  std::printf(
      "| run | simulated s | wall s | real-time factor | real-time factor (CPU time) | "
      "control step us | physics us | IK us | contacts us | FSM + DMP + records us |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [file, action] : cases) {
    auto scene = LoadScene(std::string(ROAR_EXEC_TEST_DATA) + "/" + file);
    if (!scene.ok()) {
      std::cerr << scene.status() << "\n";
      return 1;
    }
    Row exec, idle;
    exec.what = action;
    idle.what = "baseline: idle arm, same world";
    for (int r = 0; r < runs; ++r) {
      auto arm = CreateArm("mujoco", *scene);
      if (!arm.ok()) {
        std::cerr << arm.status() << "\n";
        return 1;
      }
      ArmTimings before = (*arm)->timings();
      double t0 = (*arm)->time();
      Executor executor(*library, **arm);
      auto start = Clock::now();
      double cpu = CpuNow();
      ExecutionReport report = executor.Execute(*ParseActionCall(action));
      exec.wall += Since(start);
      exec.cpu += CpuNow() - cpu;
      if (!report.status.ok()) {
        std::cerr << report.status << "\n";
        return 1;
      }
      double sim = (*arm)->time() - t0;
      ArmTimings after = (*arm)->timings();
      exec.sim += sim;
      exec.steps += after.control_steps - before.control_steps;
      exec.t.physics += after.physics - before.physics;
      exec.t.ik += after.ik - before.ik;
      exec.t.contacts += after.contacts - before.contacts;
      // The same simulated time with the arm holding still: physics and contacts only.
      auto still = CreateArm("mujoco", *scene);
      before = (*still)->timings();
      start = Clock::now();
      cpu = CpuNow();
      (void)(*still)->Wait(sim, nullptr, {});
      idle.wall += Since(start);
      idle.cpu += CpuNow() - cpu;
      after = (*still)->timings();
      idle.sim += sim;
      idle.steps += after.control_steps - before.control_steps;
      idle.t.physics += after.physics - before.physics;
      idle.t.ik += after.ik - before.ik;
      idle.t.contacts += after.contacts - before.contacts;
    }
    PrintRow(exec);
    PrintRow(idle);
  }

  // DMPs: the curved demonstration of the tests (76 samples, 1.5 s) and a rollout of 1.5 s at
  // the 10 ms control period (1 ms integration steps).
  std::vector<TrajectorySample> demo;
  for (int i = 0; i <= 75; ++i) {
    double u = i / 75.0, s = u * u * u * (10 - 15 * u + 6 * u * u);
    demo.push_back(
        {1.5 * u, {0.2 + 0.3 * s, 0.04 * std::sin(2 * M_PI * s), 0.5 + 0.1 * std::sin(M_PI * s)}});
  }
  int reps = 20 * runs;
  auto start = Clock::now();
  absl::StatusOr<Dmp> dmp = absl::UnknownError("not fitted");
  for (int r = 0; r < reps; ++r) dmp = Dmp::Fit(demo);
  double fit = Since(start) / reps;
  start = Clock::now();
  size_t n = 0;
  for (int r = 0; r < reps; ++r)
    n += dmp->Rollout({0.5, -0.1, 0.45}, {0.5, 0.15, 0.45}, 1.5, 0.01).size();
  double rollout = Since(start) / reps;
  Dmp unforced = Dmp::Unforced(1.5);
  start = Clock::now();
  for (int r = 0; r < reps; ++r)
    n += unforced.Rollout({0.5, -0.1, 0.45}, {0.5, 0.15, 0.45}, 1.5, 0.01).size();
  double baseline = Since(start) / reps;
  std::printf("\n| DMP (%d bases, 3 dimensions) | time ms |\n|---|---|\n", DmpParameters().basis);
  std::printf("| fit: 76-sample demonstration, 1.5 s (resampled at 1 kHz) | %.3f |\n", fit * 1e3);
  std::printf("| rollout: 1.5 s, 151 samples, 1 ms integration | %.3f |\n", rollout * 1e3);
  std::printf("| baseline: unforced rollout, same steps | %.3f |\n", baseline * 1e3);
  return n > 0 ? 0 : 1;
}
