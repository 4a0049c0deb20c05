// `roar-robot run --domain D --problem P --scene S --server ADDR`: the whole loop of the paper
// on the simulated arm. Affordances from ROAR -> plan -> object substitution (Alg. 1) ->
// execution of each step through the FSM executor of the action library, printing per step each
// SEC column expected and observed; after each step the affordances it relied on are recorded
// in ROAR as `execution` observations (held 1, failed 0).
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "command.h"
#include "command_util.h"
#include "push_option.h"
#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/robot/exec/action_library.h"
#include "roar/robot/exec/effects.h"
#include "roar/robot/exec/png.h"
#include "roar/robot/plan_execution.h"
#include "roar/robot/substitution.h"
#include "video_option.h"

namespace roar::robot::cli {
namespace {

using json = nlohmann::json;

constexpr const char* kProgram = "roar-robot run";

// Exit code of a failed load: a missing file is "not found", anything else bad input.
int LoadFailure(const absl::Status& s) { return FailWith(kProgram, s, LoadExitCode(s)); }

int ServerFailure(const absl::Status& s) { return FailWith(kProgram, s, ServerExitCode(s)); }

std::string Fixed(double v, int decimals = 2) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(decimals);
  o << v;
  return o.str();
}

json ColumnsJson(const exec::ExecutionReport& r) {
  json cols = json::array();
  for (const auto& c : r.columns) {
    cols.push_back({{"column", c.column},
                    {"expected", exec::RelationsString(c.expected)},
                    {"observed", exec::RelationsString(c.observed)},
                    {"time", c.time},
                    {"matched", c.matched}});
  }
  return cols;
}

json WorldJson(const std::vector<exec::ObjectState>& world) {
  json out = json::array();
  for (const auto& o : world) {
    json contents = json::object();
    for (const auto& [name, n] : o.contents) contents[name] = n;
    out.push_back({{"name", o.name}, {"pieces", o.pieces}, {"contents", contents}});
  }
  return out;
}

void PrintStep(size_t index, size_t count, const StepOutcome& s) {
  const auto& r = s.report;
  std::cout << "step " << index + 1 << "/" << count << ": " << r.call.ToString() << " —";
  for (int k = 0; k < exec::kRoleCount; ++k) {
    if (!r.roles[k].empty()) {
      std::cout << " " << exec::RoleName(exec::Role(k)) << "=" << r.roles[k];
    }
  }
  std::cout << "\n  column  time(s)  expected  observed\n";
  for (const auto& c : r.columns) {
    std::cout << "  " << std::left << std::setw(8) << c.column << std::setw(9) << Fixed(c.time)
              << std::setw(10) << exec::RelationsString(c.expected) << std::setw(10)
              << exec::RelationsString(c.observed) << (c.matched ? "ok" : "MISMATCH") << "\n";
  }
  std::cout << std::right;
  if (r.status.ok()) {
    std::cout << "  ActionDone: all " << r.expected_sec.columns() << " columns observed in "
              << Fixed(s.simulated_seconds) << " s simulated (" << Fixed(s.wall_seconds)
              << " s wall)\n";
  } else {
    std::cout << "  Error: " << r.status.message() << "\n";
  }
  if (r.call.name == "stir" && r.status.ok()) {
    exec::StirringMeasure m = exec::MeasureStirring(r);
    std::cout << "  stirring: " << Fixed(m.revolutions, 1) << " revolutions of radius "
              << Fixed(m.radius * 100, 1) << " cm, " << Fixed(m.period) << " s each"
              << ", touching the bowl or its contents " << Fixed(100 * m.touching_fraction, 0)
              << "% of the time\n";
  }
  if (s.recorded) {
    std::cout << "  recorded in ROAR: execution " << Fixed(s.recorded_score, 0) << " for";
    for (size_t k = 0; k < s.relied.size(); ++k) {
      std::cout << (k ? "," : "") << " " << s.relied[k].object << " " << s.relied[k].predicate;
    }
    std::cout << "\n";
  }
}

int RunRun(std::span<const std::string> args) {
  std::string domain_path, problem_path, scene_path, server = "127.0.0.1:50051";
  std::string snapshots, snapshot_size, push, models_dir;
  std::string actions_dir = exec::ActionLibraryDirFromEnv();
  if (const char* m = std::getenv("ROAR_MODEL_DIR")) models_dir = m;
  int64_t timeout_ms = 5000;
  bool json_out = false, no_record = false;
  SubstitutionOptions substitution;
  VideoFlags video_flags;
  roar::cli::ArgParser p(
      kProgram, "--domain D --problem P --scene S [--server ADDR] [options]",
      "Plans with object substitution against the ROAR server (like `roar-robot plan --scene`),\n"
      "then executes each step of the plan on the simulated arm through the SEC executor of the\n"
      "action library, printing per step each SEC column expected and observed. After each\n"
      "step the affordances it relied on are recorded in ROAR as `execution` observations\n"
      "(score 1 when the step held, 0 when it failed); execution stops at the first failed\n"
      "step.\n"
      "With --video the simulation is filmed offscreen into a video file (written whole or\n"
      "not at all: a bad path is an input error, before anything runs).\n"
      "Exit codes: 0 every step executed, 1 no plan or a step failed, 2 usage or input error,\n"
      "3 a file was not found, 4 the server could not be reached.");
  p.Option("domain", &domain_path, "D", "the PDDL domain file (declares its affordances)")
      .Option("problem", &problem_path, "P", "the prototypical PDDL problem")
      .Option("scene", &scene_path, "S", "the scene file (*.scene.json): what is present, where")
      .Option("server", &server, "ADDR", "the ROAR server")
      .Option("timeout-ms", &timeout_ms, "MS", "deadline of each call to the server")
      .Option("min-score", &substitution.min_score, "X", "an affordance holds with score >= X")
      .Option("min-confidence", &substitution.min_confidence, "X", "... and confidence >= X")
      .Flag("known-only", &substitution.known_only, "only known facts, no inferred ones")
      .Flag("no-record", &no_record, "do not record the outcomes in ROAR")
      .Flag("json", &json_out, "print the result as one JSON object")
      .Option("snapshots", &snapshots, "DIR",
              "write a PNG frame at each SEC column (DIR/stepN-ACTION-column-NN.png)")
      .Option("snapshot-size", &snapshot_size, "WxH",
              "frame size (default the model's offscreen size, 640x480)")
      .Option("push", &push, "OBJ:FX,FY,FZ@T+D",
              "push an object with a force (N) from simulated second T for D seconds")
      .Option("actions", &actions_dir, "DIR",
              "action library directory (default $ROAR_ACTION_LIBRARY_DIR, else built in)")
      .Option("models", &models_dir, "DIR",
              "simulation model directory (default $ROAR_MODEL_DIR, else built in)");
  AddVideoOptions(p, &video_flags);
  if (auto code = ParseOrExit(p, args, kProgram)) return *code;
  if (domain_path.empty() || problem_path.empty() || scene_path.empty()) {
    std::cerr << kProgram << ": --domain, --problem and --scene are required\n";
    return roar::cli::kExitUsage;
  }
  if (auto code = CheckThresholds(substitution, kProgram)) return *code;
  exec::CameraView view;
  if (!snapshot_size.empty()) {
    size_t x = snapshot_size.find('x');
    if (x == std::string::npos || !absl::SimpleAtoi(snapshot_size.substr(0, x), &view.width) ||
        !absl::SimpleAtoi(snapshot_size.substr(x + 1), &view.height) || view.width <= 0 ||
        view.height <= 0) {
      std::cerr << kProgram << ": --snapshot-size '" << snapshot_size
                << "': expected WIDTHxHEIGHT, e.g. 320x240\n";
      return roar::cli::kExitUsage;
    }
  }
  // The video file is opened first: a path that cannot be written stops before anything runs.
  std::unique_ptr<exec::ExecutionVideo> video;
  if (!video_flags.path.empty()) {
    auto opened = OpenVideo(video_flags);
    if (!opened.ok()) return FailWith(kProgram, opened.status(), roar::cli::kExitUsage);
    video = std::move(*opened);
  }
  PlanExecutionOptions options;
  options.arm.model_dir = models_dir;
  options.record = !no_record;
  if (!push.empty()) {
    auto d = ParsePush(push);
    if (!d.ok()) return FailWith(kProgram, d.status(), roar::cli::kExitUsage);
    options.arm.disturbances.push_back(*d);
  }
  auto task = LoadPlanningTask(domain_path, problem_path);
  if (!task.ok()) return LoadFailure(task.status());
  auto scene = LoadScene(scene_path);
  if (!scene.ok()) return LoadFailure(scene.status());
  auto library = exec::ActionLibrary::Load(actions_dir);
  if (!library.ok()) return LoadFailure(library.status());

  roar::Client client(roar::ClientOptions{.address = server,
                                          .deadline = std::chrono::milliseconds(timeout_ms),
                                          .max_attempts = 4,
                                          .initial_backoff = std::chrono::milliseconds(50)});
  auto planned = PlanWithSubstitution(task->domain, task->affordances, task->problem, *scene,
                                      client, substitution);
  if (!planned.ok()) return ServerFailure(planned.status());
  json out;
  out["scene"] = scene->name;
  out["missing"] = planned->missing;
  json subs = json::array();
  for (const auto& s : planned->substitutions) {
    subs.push_back({{"missing", s.missing}, {"chosen", s.chosen}, {"required", s.required}});
  }
  out["substitutions"] = subs;
  json plan_json = json::array();
  for (const auto& s : planned->plan) plan_json.push_back(s.ToString());
  out["plan"] = plan_json;
  if (!json_out) {
    for (const auto& s : planned->substitutions) {
      std::cout << "substitution: " << s.missing << " -> " << (s.chosen.empty() ? "none" : s.chosen)
                << "\n";
    }
  }
  if (!planned->has_plan) {
    out["status"] = "no plan";
    out["explanation"] = planned->explanation;
    if (json_out) {
      std::cout << out.dump() << "\n";
    } else {
      std::cout << "no plan: " << planned->explanation << "\n";
    }
    return roar::cli::kExitFailure;
  }
  if (!json_out) {
    std::cout << "plan (" << planned->plan.size() << " steps):\n";
    for (const auto& s : planned->plan) std::cout << "  " << s.ToString() << "\n";
  }

  // Snapshots: a frame at each SEC column of each step, and one where a step failed.
  exec::ArmBackend* arm = nullptr;
  size_t step_index = 0;
  absl::Status snapshot_status;
  auto step_title = [&](size_t i) {
    return absl::StrCat("step ", i + 1, "/", planned->plan.size(), " ",
                        CallOf(planned->plan[i]).ToString());
  };
  options.on_start = [&](exec::ArmBackend& a) {
    arm = &a;
    if (video) {
      video->Attach(&a);
      video->SetTitle(step_title(0));
    }
  };
  if (video) {
    options.executor.on_control_step = [&](const exec::StepProgress& progress) {
      video->OnControlStep(progress);
    };
  }
  if (!snapshots.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(snapshots, ec);
    if (ec) {
      std::cerr << kProgram << ": cannot create " << snapshots << ": " << ec.message() << "\n";
      return roar::cli::kExitFailure;
    }
    options.executor.on_column = [&](const exec::ColumnObservation& c) {
      if (arm == nullptr) return;
      auto image = arm->Snapshot(view);
      std::string file =
          absl::StrCat(snapshots, "/step", step_index + 1, "-", planned->plan[step_index].action,
                       "-column-", absl::Dec(c.column, absl::kZeroPad2), ".png");
      absl::Status s = image.ok() ? exec::WritePng(*image, file) : image.status();
      if (snapshot_status.ok()) snapshot_status = s;
    };
  }
  options.on_step = [&](const StepOutcome& s, exec::ArmBackend& a) {
    if (!snapshots.empty() && !s.report.status.ok()) {
      auto image = a.Snapshot(view);
      if (image.ok()) {
        snapshot_status.Update(
            exec::WritePng(*image, absl::StrCat(snapshots, "/step", step_index + 1, "-error.png")));
      }
    }
    if (!json_out) PrintStep(step_index, planned->plan.size(), s);
    ++step_index;
    // Execution stops at the first failed step; the video ends while the arm still exists.
    if (video && !s.report.status.ok()) {
      video->End(absl::StrCat("failed at step ", step_index));
    } else if (video && step_index == planned->plan.size()) {
      video->End("done");
    } else if (video) {
      video->SetTitle(step_title(step_index));
    }
  };
  auto executed = ExecutePlan(task->domain, task->affordances, planned->plan, *scene, *library,
                              &client, options);
  if (!executed.ok()) return ServerFailure(executed.status());
  absl::Status video_status;
  if (video) {
    video_status = video->Finish();
    if (video_status.ok())
      out["video"] = {{"file", video_flags.path},
                      {"summary", video->Summary()},
                      {"render_seconds", video->render_seconds()},
                      {"encode_seconds", video->encode_seconds()}};
  }
  std::string world = exec::DescribeWorld(executed->world);
  if (json_out) {
    json steps = json::array();
    for (const auto& s : executed->steps) {
      json relied = json::array();
      for (const auto& a : s.relied) {
        relied.push_back({{"object", a.object},
                          {"predicate", a.predicate},
                          {"action", a.action},
                          {"role", a.role}});
      }
      json step = {{"step", s.report.call.ToString()},
                   {"ok", s.report.status.ok()},
                   {"state", std::string(exec::FsmStateName(s.report.final_state))},
                   {"error", s.report.status.ok() ? "" : std::string(s.report.status.message())},
                   {"columns", ColumnsJson(s.report)},
                   {"relied", relied},
                   {"recorded", s.recorded},
                   {"recorded_score", s.recorded_score},
                   {"simulated_seconds", s.simulated_seconds},
                   {"wall_seconds", s.wall_seconds}};
      if (s.report.call.name == "stir" && s.report.status.ok()) {
        exec::StirringMeasure m = exec::MeasureStirring(s.report);
        step["stirring"] = {{"revolutions", m.revolutions},
                            {"radius", m.radius},
                            {"period", m.period},
                            {"touching_throughout", m.touching_throughout},
                            {"touching_fraction", m.touching_fraction}};
      }
      steps.push_back(step);
    }
    out["status"] = executed->completed ? "done" : "failed";
    out["steps"] = steps;
    out["world"] = WorldJson(executed->world);
    out["simulated_seconds"] = executed->simulated_seconds;
    out["wall_seconds"] = executed->wall_seconds;
    std::cout << out.dump() << "\n";
  } else {
    if (!world.empty()) std::cout << "world: " << world << "\n";
    std::cout << (executed->completed ? "done" : "failed") << ": " << executed->steps.size() << "/"
              << planned->plan.size() << " steps executed in " << Fixed(executed->simulated_seconds)
              << " s simulated (" << Fixed(executed->wall_seconds) << " s wall)\n";
    if (video && video_status.ok()) std::cout << video->Summary() << "\n";
  }
  if (!snapshot_status.ok()) {
    std::cerr << kProgram << ": snapshots: " << snapshot_status.message() << "\n";
  }
  if (!video_status.ok()) {
    return FailWith(kProgram, video_status, roar::cli::kExitFailure);
  }
  return executed->completed ? roar::cli::kExitOk : roar::cli::kExitFailure;
}

const CommandRegistrar kRun({"run",
                             "plan with substitution against ROAR, execute on the simulated arm, "
                             "record the outcomes",
                             &RunRun});

}  // namespace
}  // namespace roar::robot::cli
