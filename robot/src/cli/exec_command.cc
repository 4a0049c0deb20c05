// `roar-robot exec --scene S --action 'cut(cucumber,knife,board)'`: runs one action on the
// simulated arm, prints each SEC column expected and observed, writes the trajectory (CSV) and
// the event log (JSON).
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "command_util.h"
#include "push_option.h"
#include "roar/common/args.h"
#include "roar/exec/action_library.h"
#include "roar/exec/arm.h"
#include "roar/exec/effects.h"
#include "roar/exec/executor.h"
#include "roar/exec/learn.h"
#include "roar/exec/png.h"
#include "video_option.h"

namespace roar::robot::cli {
namespace {

using namespace roar::exec;  // NOLINT: a command file, not a header

constexpr const char* kProgram = "roar-robot exec";

int Fail(const absl::Status& s) {
  return FailWith(kProgram, s,
                  absl::IsNotFound(s) ? roar::cli::kExitNotFound : roar::cli::kExitFailure);
}

bool WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  return static_cast<bool>(out);
}

int RunExec(std::span<const std::string> args) {
  std::string scene_file, action_text, backend = "mujoco";
  SimulationDirs dirs;
  std::string trajectory_file = "trajectory.csv", events_file = "events.json";
  std::string push, snapshots, demo_out, demo_name;
  VideoFlags video_flags;
  roar::cli::ArgParser p(kProgram, "--scene FILE --action 'NAME(ARGS)' [options]",
                         "Runs one planning action on the (simulated) arm through the SEC "
                         "executor; prints each SEC column expected and observed.");
  p.Option("scene", &scene_file, "FILE", "the scene file (*.scene.json) the world is built from")
      .Option("action", &action_text, "ACTION", "the action, e.g. 'cut(cucumber,knife,board)'")
      .Option("backend", &backend, "NAME", "arm backend")
      .Option("trajectory", &trajectory_file, "FILE", "where to write the trajectory (CSV)")
      .Option("events", &events_file, "FILE", "where to write the event log (JSON)")
      .Option("snapshots", &snapshots, "DIR",
              "write a PNG frame at each SEC column into DIR (column-NN.png)")
      .Option("demo-out", &demo_out, "FILE",
              "record the execution as a demonstration for `roar-robot learn-action`")
      .Option("demo-name", &demo_name, "NAME",
              "with --demo-out: the name of the action to learn (default: the action's)");
  AddSimulationOptions(p, &dirs);
  AddPushOption(p, &push);
  AddVideoOptions(p, &video_flags);
  if (auto code = p.ParseOrExit(args)) return *code;
  if (scene_file.empty() || action_text.empty()) {
    std::cerr << "roar-robot exec: --scene and --action are required\n";
    return roar::cli::kExitUsage;
  }
  auto call = ParseActionCall(action_text);
  if (!call.ok()) return FailWith(kProgram, call.status(), roar::cli::kExitUsage);
  // A video path that cannot be written stops before anything runs.
  std::unique_ptr<ExecutionVideo> video;
  if (!video_flags.path.empty()) {
    auto opened = OpenVideo(video_flags);
    if (!opened.ok()) return FailWith(kProgram, opened.status(), roar::cli::kExitUsage);
    video = std::move(*opened);
  }
  ArmOptions options;
  options.model_dir = dirs.models;
  if (!push.empty()) {
    auto d = ParsePush(push);
    if (!d.ok()) return FailWith(kProgram, d.status(), roar::cli::kExitUsage);
    options.disturbances.push_back(*d);
  }
  auto library = ActionLibrary::Load(dirs.actions);
  if (!library.ok()) return Fail(library.status());
  auto scene = exec::LoadScene(scene_file);
  if (!scene.ok()) return Fail(scene.status());
  auto wall = std::chrono::steady_clock::now();
  auto arm = CreateArm(backend, *scene, options);
  if (!arm.ok()) return Fail(arm.status());
  ExecutorOptions exec_options;
  absl::Status snapshot_status;
  if (video) {
    video->Attach(arm->get());
    video->SetTitle(call->ToString());
    exec_options.on_control_step = [&](const StepProgress& progress) {
      video->OnControlStep(progress);
    };
  }
  if (!snapshots.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(snapshots, ec);
    exec_options.on_column = [&](const ColumnObservation& c) {
      auto image = (*arm)->Snapshot(CameraView{});
      absl::Status s =
          image.ok() ? WritePng(*image, absl::StrCat(snapshots, "/column-",
                                                     absl::Dec(c.column, absl::kZeroPad2), ".png"))
                     : image.status();
      if (snapshot_status.ok()) snapshot_status = s;
    };
  }
  // The role objects' origins before anything moves (a demonstration anchors goals on them).
  std::array<Vec3, kRoleCount> start_origins{};
  if (const ActionDefinition* def = library->Find(call->name); def != nullptr) {
    for (int r = 0; r < kRoleCount; ++r) {
      const RoleBinding& b = def->roles[r];
      std::string name;
      if (b.parameter >= 0 && b.parameter < static_cast<int>(call->arguments.size())) {
        name = call->arguments[b.parameter];
      } else if (r == static_cast<int>(Role::kManipulator)) {
        name = (*arm)->manipulator();
      }
      if (auto info = (*arm)->Object(name); !name.empty() && info.ok()) {
        start_origins[r] = info->pose.position;
      }
    }
  }
  Executor executor(*library, **arm, exec_options);
  ExecutionReport report = executor.Execute(*call);
  if (!demo_out.empty()) {
    const ActionDefinition* def = library->Find(call->name);
    if (def == nullptr || !report.status.ok()) {
      std::cerr << "roar-robot exec: no demonstration written (the execution failed)\n";
    } else if (!WriteFile(demo_out, DemonstrationJson(report, *def, start_origins,
                                                      demo_name.empty() ? def->name : demo_name))) {
      std::cerr << "roar-robot exec: cannot write " << demo_out << "\n";
      return roar::cli::kExitFailure;
    }
  }
  if (!snapshots.empty() && !report.status.ok()) {
    // The frame where it went wrong.
    auto image = (*arm)->Snapshot(CameraView{});
    if (image.ok()) snapshot_status.Update(WritePng(*image, snapshots + "/error.png"));
  }
  absl::Status video_status;
  if (video) {
    video->End(report.status.ok() ? "ActionDone" : "Error");
    video_status = video->Finish();
  }
  double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();

  std::cout << report.call.ToString() << ":";
  for (int r = 0; r < kRoleCount; ++r) {
    if (!report.roles[r].empty()) std::cout << " " << RoleName(Role(r)) << "=" << report.roles[r];
  }
  std::cout << "\nrows: ";
  for (int r = 0; r < kPairCount; ++r) std::cout << (r ? ", " : "") << r + 1 << " " << RowName(r);
  std::cout << "\ncolumn  time(s)  expected  observed\n";
  for (const auto& c : report.columns) {
    std::cout << std::left << std::setw(8) << c.column << std::setw(9) << std::fixed
              << std::setprecision(2) << c.time << std::setw(10) << RelationsString(c.expected)
              << std::setw(10) << RelationsString(c.observed) << (c.matched ? "ok" : "MISMATCH")
              << "\n";
  }
  if (report.status.ok()) {
    std::cout << "ActionDone: all " << report.expected_sec.columns() << " columns observed in "
              << std::setprecision(2) << report.trajectory.back().time << " s simulated (" << wall_s
              << " s wall)\n";
  } else {
    std::cout << "Error: " << report.status.message() << "\n";
  }
  if (std::string world = DescribeWorld(WorldState(**arm)); !world.empty()) {
    std::cout << "world: " << world << "\n";
  }
  if (video && video_status.ok()) std::cout << video->Summary() << "\n";
  if (!video_status.ok()) return FailWith(kProgram, video_status, roar::cli::kExitFailure);
  if (!WriteFile(trajectory_file, TrajectoryCsv(report)) ||
      !WriteFile(events_file, EventLogJson(report))) {
    std::cerr << "roar-robot exec: cannot write " << trajectory_file << " or " << events_file
              << "\n";
    return roar::cli::kExitFailure;
  }
  if (!report.status.ok()) {
    return absl::IsNotFound(report.status) ? roar::cli::kExitNotFound : roar::cli::kExitFailure;
  }
  return roar::cli::kExitOk;
}

const roar::cli::CommandRegistrar kExec("exec",
                                        "run one action on the simulated arm (SEC executor)",
                                        &RunExec);

}  // namespace
}  // namespace roar::robot::cli
