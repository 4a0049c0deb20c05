// `roar-robot learn-action --demo FILE`: a demonstration (time-stamped relations + manipulator
// trajectory) becomes a library action: SEC extraction, segmentation at the SEC's columns, one
// DMP per segment. With --scene and --call the new action is executed on the simulated arm.
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "command_util.h"
#include "roar/common/args.h"
#include "roar/exec/action_library.h"
#include "roar/exec/arm.h"
#include "roar/exec/executor.h"
#include "roar/exec/learn.h"

namespace roar::robot::cli {
namespace {

using namespace roar::exec;  // NOLINT: a command file, not a header

constexpr const char* kProgram = "roar-robot learn-action";

int RunLearn(std::span<const std::string> args) {
  std::string demo_file, out, scene_file, call_text;
  SimulationDirs dirs;
  double min_duration = 0.03;
  roar::cli::ArgParser p(
      kProgram, "--demo FILE [--out PATH] [--scene S --call 'NAME(ARGS)']",
      "Learns a library action from a demonstration: extracts the SEC from the demonstration's\n"
      "time-stamped relations, cuts the manipulator's trajectory at the SEC's columns and fits\n"
      "one DMP per segment (goals relative to the objects the segments reach). Writes the\n"
      "action file (NAME.action.json) into --out (a directory, or a file name), else prints it.\n"
      "With --scene and --call, executes the new action on the simulated arm and prints each\n"
      "SEC column expected and observed. `roar-robot exec --demo-out FILE` records a\n"
      "demonstration from an execution.\n"
      "Exit codes: 0 learned (and executed), 1 the execution failed, 2 bad demonstration or\n"
      "usage, 3 a file was not found.");
  p.Option("demo", &demo_file, "FILE", "the demonstration (JSON: relations, trajectory, roles)")
      .Option("out", &out, "PATH", "where to write the action file (directory or file)")
      .Option("min-duration", &min_duration, "S",
              "relation changes lasting less are contact chatter (default 0.03)")
      .Option("scene", &scene_file, "S", "execute the learned action in this scene")
      .Option("call", &call_text, "ACTION", "... as this call, e.g. 'stack(cup,hand,table,box)'");
  AddSimulationOptions(p, &dirs);
  if (auto code = p.ParseOrExit(args)) return *code;
  if (demo_file.empty()) {
    std::cerr << kProgram << ": --demo is required\n";
    return roar::cli::kExitUsage;
  }
  if (scene_file.empty() != call_text.empty()) {
    std::cerr << kProgram << ": --scene and --call go together\n";
    return roar::cli::kExitUsage;
  }
  std::ifstream in(demo_file, std::ios::binary);
  if (!in) {
    std::cerr << kProgram << ": cannot open " << demo_file << "\n";
    return roar::cli::kExitNotFound;
  }
  std::stringstream text;
  text << in.rdbuf();
  auto learned = LearnAction(text.str(), demo_file, min_duration);
  if (!learned.ok()) {
    std::cerr << kProgram << ": " << learned.status().message() << "\n";
    return roar::cli::kExitUsage;
  }
  const ActionDefinition& a = learned->action;
  std::cerr << "learned " << a.name << "(";
  for (size_t i = 0; i < a.parameters.size(); ++i) std::cerr << (i ? ", " : "") << a.parameters[i];
  std::cerr << "): " << a.sec.columns() << " SEC columns\n" << a.sec.ToString();
  for (size_t k = 0; k < a.transitions.size(); ++k) {
    std::cerr << "column " << k + 2 << " (from " << std::fixed << std::setprecision(2)
              << learned->column_times[k] << " s):";
    for (const auto& prim : a.transitions[k]) std::cerr << " " << prim.name;
    std::cerr << "\n";
  }
  std::string file = a.name + ".action.json";
  if (out.empty()) {
    std::cout << learned->json << "\n";
  } else {
    std::filesystem::path path(out);
    if (std::filesystem::is_directory(path)) path /= file;
    std::ofstream o(path, std::ios::binary);
    o << learned->json << "\n";
    if (!o) {
      std::cerr << kProgram << ": cannot write " << path.string() << "\n";
      return roar::cli::kExitFailure;
    }
    std::cerr << "wrote " << path.string() << "\n";
  }
  if (scene_file.empty()) return roar::cli::kExitOk;

  auto call = ParseActionCall(call_text);
  if (!call.ok()) {
    std::cerr << kProgram << ": " << call.status().message() << "\n";
    return roar::cli::kExitUsage;
  }
  auto library = ActionLibrary::Load(dirs.actions);
  if (!library.ok()) {
    std::cerr << kProgram << ": " << library.status().message() << "\n";
    return roar::cli::kExitUsage;
  }
  if (auto s = library->Add(learned->action); !s.ok()) {
    std::cerr << kProgram << ": " << s.message() << "\n";
    return roar::cli::kExitUsage;
  }
  auto scene = exec::LoadScene(scene_file);
  if (!scene.ok()) {
    std::cerr << kProgram << ": " << scene.status().message() << "\n";
    return absl::IsNotFound(scene.status()) ? roar::cli::kExitNotFound : roar::cli::kExitUsage;
  }
  ArmOptions options;
  options.model_dir = dirs.models;
  auto arm = CreateArm("mujoco", *scene, options);
  if (!arm.ok()) {
    std::cerr << kProgram << ": " << arm.status().message() << "\n";
    return roar::cli::kExitFailure;
  }
  Executor executor(*library, **arm);
  ExecutionReport r = executor.Execute(*call);
  std::cout << r.call.ToString() << "\ncolumn  time(s)  expected  observed\n";
  for (const auto& c : r.columns) {
    std::cout << std::left << std::setw(8) << c.column << std::setw(9) << std::fixed
              << std::setprecision(2) << c.time << std::setw(10) << RelationsString(c.expected)
              << std::setw(10) << RelationsString(c.observed) << (c.matched ? "ok" : "MISMATCH")
              << "\n";
  }
  if (!r.status.ok()) {
    std::cout << "Error: " << r.status.message() << "\n";
    return roar::cli::kExitFailure;
  }
  std::cout << "ActionDone: all " << r.expected_sec.columns() << " columns observed\n";
  return roar::cli::kExitOk;
}

const roar::cli::CommandRegistrar kLearn("learn-action",
                                         "learn a library action from a demonstration (SEC + DMPs)",
                                         &RunLearn);

}  // namespace
}  // namespace roar::robot::cli
