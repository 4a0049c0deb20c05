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
#include "absl/strings/str_join.h"
#include "command_util.h"
#include "push_option.h"
#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/exec/action_library.h"
#include "roar/exec/effects.h"
#include "roar/exec/png.h"
#include "roar/robot/closed_loop.h"
#include "roar/robot/perception.h"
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
    for (size_t k = 0; k < s.evidence.size(); ++k) {
      std::cout << (k ? "," : "") << " " << s.evidence[k].object << " " << s.evidence[k].predicate;
    }
    std::cout << "\n";
  } else if (!r.status.ok() && !IsAffordanceFailure(s.failure.kind)) {
    std::cout << "  not recorded in ROAR: a failure of kind '" << FailureKindName(s.failure.kind)
              << "' is no affordance evidence\n";
  }
}

int RunRun(std::span<const std::string> args) {
  std::string domain_path, problem_path, scene_path;
  std::string snapshots, snapshot_size, push;
  ServerFlags server;
  SimulationDirs dirs;
  int64_t max_attempts = 3;
  std::string state_path;
  bool json_out = false, no_record = false;
  SubstitutionOptions substitution;
  VideoFlags video_flags;
  roar::cli::ArgParser p(
      kProgram, "--domain D --problem P --scene S [--server ADDR] [options]",
      "Perceives the simulated world into the planning state (--state), plans from it with\n"
      "object substitution against the ROAR server (like `roar-robot plan --scene`), then\n"
      "executes each step on the simulated arm through the SEC executor of the action library,\n"
      "printing per step each SEC column expected and observed; each step's poses are checked\n"
      "for reachability before it moves. A failed step is classified and recovered from\n"
      "(unreachable or a tool that did not work: plan again with ROAR's next substitute; a\n"
      "slipped grasp: retry once; the world not as expected: plan again from it), for at most\n"
      "--max-attempts plans; the goal is checked against the world at the end. A step that\n"
      "held records score 1 for the affordances it relied on in ROAR (`execution`), a tool or\n"
      "object that did not do its part 0 for its own; kinematic failures record nothing.\n"
      "With --video the simulation is filmed offscreen into a video file (written whole or\n"
      "not at all: a bad path is an input error, before anything runs).\n"
      "Exit codes: 0 the goal holds, 1 no plan, gave up, or the goal is false, 2 usage or input "
      "error,\n"
      "3 a file was not found, 4 the server could not be reached.");
  p.Option("domain", &domain_path, "D", "the PDDL domain file (declares its affordances)")
      .Option("problem", &problem_path, "P", "the prototypical PDDL problem")
      .Option("scene", &scene_path, "S", "the scene file (*.scene.json): what is present, where")
      .Flag("no-record", &no_record, "do not record the outcomes in ROAR")
      .Option("state", &state_path, "FILE",
              "how the world becomes the planning state (default: state.json beside the problem; "
              "'none': the problem's initial state as written)")
      .Option("max-attempts", &max_attempts, "N",
              "plans executed at most before giving up (default 3)")
      .Flag("json", &json_out, "print the result as one JSON object")
      .Option("snapshots", &snapshots, "DIR",
              "write a PNG frame at each SEC column (DIR/stepN-ACTION-column-NN.png)")
      .Option("snapshot-size", &snapshot_size, "WxH",
              "frame size (default the model's offscreen size, 640x480)");
  AddServerOptions(p, &server);
  AddSubstitutionOptions(p, &substitution);
  AddPushOption(p, &push);
  AddSimulationOptions(p, &dirs);
  AddVideoOptions(p, &video_flags);
  if (auto code = p.ParseOrExit(args)) return *code;
  if (domain_path.empty() || problem_path.empty() || scene_path.empty()) {
    std::cerr << kProgram << ": --domain, --problem and --scene are required\n";
    return roar::cli::kExitUsage;
  }
  if (auto code = CheckThresholds(substitution, kProgram)) return *code;
  if (max_attempts < 1 || max_attempts > 100) {
    std::cerr << kProgram << ": --max-attempts " << max_attempts << ": expected 1 to 100\n";
    return roar::cli::kExitUsage;
  }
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
  options.arm.model_dir = dirs.models;
  options.record = !no_record;
  if (!push.empty()) {
    auto d = ParsePush(push);
    if (!d.ok()) return FailWith(kProgram, d.status(), roar::cli::kExitUsage);
    options.arm.disturbances.push_back(*d);
  }
  auto task = LoadPlanningTask(domain_path, problem_path);
  if (!task.ok()) return LoadFailure(task.status());
  auto scene = exec::LoadScene(scene_path);
  if (!scene.ok()) return LoadFailure(scene.status());
  auto library = exec::ActionLibrary::Load(dirs.actions);
  if (!library.ok()) return LoadFailure(library.status());

  json out;
  StateMapping mapping;
  if (state_path.empty()) {
    auto beside = std::filesystem::path(problem_path).parent_path() / "state.json";
    if (std::filesystem::exists(beside)) state_path = beside.string();
  }
  if (!state_path.empty() && state_path != "none") {
    auto m = LoadStateMapping(state_path, task->domain);
    if (!m.ok()) return LoadFailure(m.status());
    mapping = std::move(*m);
  }

  roar::ClientOptions client_options = server.Client();
  client_options.max_attempts = 4;
  client_options.initial_backoff = std::chrono::milliseconds(50);
  roar::Client client(client_options);
  TaskOptions task_options;
  task_options.substitution = substitution;
  task_options.max_attempts = max_attempts;

  // Snapshots, video captions and printing follow the attempts and their steps.
  exec::ArmBackend* arm = nullptr;
  std::vector<planner::PlanStep> current_plan;
  size_t step_in_plan = 0;  // 0-based index of the running step in the current plan
  int steps_run = 0;        // steps of every attempt so far
  absl::Status snapshot_status;
  auto step_title = [&](size_t i) {
    return absl::StrCat("step ", i + 1, "/", current_plan.size(), " ",
                        CallOf(current_plan[i]).ToString());
  };
  task_options.execution = options;
  task_options.execution.on_start = [&](exec::ArmBackend& a) {
    arm = &a;
    if (video) video->Attach(&a);
  };
  if (video) {
    task_options.execution.executor.on_control_step = [&](const exec::StepProgress& progress) {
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
    task_options.execution.executor.on_column = [&](const exec::ColumnObservation& c) {
      if (arm == nullptr || step_in_plan >= current_plan.size()) return;
      auto image = arm->Snapshot(view);
      std::string file =
          absl::StrCat(snapshots, "/step", steps_run + 1, "-", current_plan[step_in_plan].action,
                       "-column-", absl::Dec(c.column, absl::kZeroPad2), ".png");
      absl::Status s = image.ok() ? exec::WritePng(*image, file) : image.status();
      if (snapshot_status.ok()) snapshot_status = s;
    };
  }
  task_options.on_plan = [&](const Attempt& a) {
    current_plan = a.plan;
    step_in_plan = 0;
    if (video && !a.plan.empty()) video->SetTitle(step_title(0));
    if (json_out) return;
    if (a.number == 1) {
      for (const auto& d : a.disagreements) {
        if (d.in_problem) std::cout << "scene: " << d.message << "\n";
      }
    }
    std::cout << "attempt " << a.number << ":\n";
    for (const auto& e : a.excluded)
      std::cout << "  left out: " << e.object << " (" << e.reason << ")\n";
    for (const auto& sub : a.planning.substitutions) {
      std::cout << "  substitution: " << sub.missing << " -> "
                << (sub.chosen.empty() ? "none" : sub.chosen) << "\n";
    }
    if (!a.has_plan) {
      std::cout << "  " << (a.explanation.rfind("no plan", 0) == 0 ? "" : "no plan: ")
                << a.explanation << "\n";
      return;
    }
    std::cout << "  plan (" << a.plan.size() << " steps, " << a.grounding << "):\n";
    for (const auto& s : a.plan) std::cout << "    " << s.ToString() << "\n";
  };
  task_options.execution.on_step = [&](const StepOutcome& s, exec::ArmBackend& a) {
    ++steps_run;
    if (!snapshots.empty() && !s.report.status.ok()) {
      auto image = a.Snapshot(view);
      if (image.ok()) {
        snapshot_status.Update(
            exec::WritePng(*image, absl::StrCat(snapshots, "/step", steps_run, "-error.png")));
      }
    }
    if (!json_out) PrintStep(step_in_plan, current_plan.size(), s);
    ++step_in_plan;
    if (video && s.report.status.ok() && step_in_plan < current_plan.size()) {
      video->SetTitle(step_title(step_in_plan));
    }
  };
  task_options.on_attempt_end = [&](const Attempt& a) {
    if (!json_out && a.failure.kind != FailureKind::kNone) {
      std::cout << "  failure: " << FailureKindName(a.failure.kind) << ": " << a.failure.cause
                << "\n  recovery: " << a.recovery << "\n";
    }
  };
  task_options.on_end = [&](const TaskResult& r, exec::ArmBackend&) {
    if (video) {
      video->End(r.executed && r.goal_holds
                     ? "done"
                     : absl::StrCat("failed after ", r.attempts.size(),
                                    r.attempts.size() == 1 ? " attempt" : " attempts"));
    }
  };
  auto executed = RunTask(task->domain, task->affordances, task->problem, *scene, mapping, *library,
                          client, task_options);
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
  bool done = executed->executed && executed->goal_holds;
  const Attempt* last = executed->attempts.empty() ? nullptr : &executed->attempts.back();
  std::string world = exec::DescribeWorld(executed->world);
  if (json_out) {
    out["scene"] = scene->name;
    json disagreements = json::array();
    if (!executed->attempts.empty()) {
      for (const auto& d : executed->attempts[0].disagreements) {
        disagreements.push_back(
            {{"atom", d.atom.ToString()}, {"in_problem", d.in_problem}, {"message", d.message}});
      }
    }
    out["disagreements"] = disagreements;
    json subs = json::array();
    json missing = json::array();
    json plan_json = json::array();
    if (last != nullptr) {
      for (const auto& m : last->planning.missing) missing.push_back(m);
      for (const auto& sub : last->planning.substitutions) {
        subs.push_back(
            {{"missing", sub.missing}, {"chosen", sub.chosen}, {"required", sub.required}});
      }
      for (const auto& s : last->plan) plan_json.push_back(s.ToString());
    }
    out["missing"] = missing;
    out["substitutions"] = subs;
    out["plan"] = plan_json;
    json steps = json::array();
    json attempts = json::array();
    for (const auto& a : executed->attempts) {
      json excluded = json::array();
      for (const auto& e : a.excluded)
        excluded.push_back({{"object", e.object}, {"reason", e.reason}});
      json aplan = json::array();
      for (const auto& s : a.plan) aplan.push_back(s.ToString());
      attempts.push_back({{"attempt", a.number},
                          {"excluded", excluded},
                          {"has_plan", a.has_plan},
                          {"explanation", a.explanation},
                          {"plan", aplan},
                          {"grounding", a.grounding},
                          {"steps", a.steps.size()},
                          {"failure",
                           {{"kind", std::string(FailureKindName(a.failure.kind))},
                            {"object", a.failure.object},
                            {"cause", a.failure.cause}}},
                          {"recovery", a.recovery}});
      for (const auto& s : a.steps) {
        json relied = json::array();
        for (const auto& r : s.relied) {
          relied.push_back({{"object", r.object},
                            {"predicate", r.predicate},
                            {"action", r.action},
                            {"role", r.role}});
        }
        json evidence = json::array();
        for (const auto& r : s.evidence) evidence.push_back(r.object + " " + r.predicate);
        json step = {{"step", s.report.call.ToString()},
                     {"attempt", s.attempt},
                     {"index", s.index},
                     {"ok", s.report.status.ok()},
                     {"state", std::string(exec::FsmStateName(s.report.final_state))},
                     {"error", s.report.status.ok() ? "" : std::string(s.report.status.message())},
                     {"failure", std::string(FailureKindName(s.failure.kind))},
                     {"columns", ColumnsJson(s.report)},
                     {"relied", relied},
                     {"evidence", evidence},
                     {"provenance", s.provenance},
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
    }
    if (last != nullptr && !last->has_plan) {
      out["explanation"] = last->explanation;
    }
    out["status"] =
        done ? "done"
             : (last != nullptr && !last->has_plan && executed->attempts.size() == 1 ? "no plan"
                                                                                     : "failed");
    out["attempts"] = attempts;
    out["steps"] = steps;
    out["goal"] = {
        {"goal", executed->goal}, {"holds", executed->goal_holds}, {"false", executed->false_goal}};
    out["account"] = executed->account;
    out["world"] = WorldJson(executed->world);
    out["simulated_seconds"] = executed->simulated_seconds;
    out["wall_seconds"] = executed->wall_seconds;
    std::cout << out.dump() << "\n";
  } else {
    if (!world.empty()) std::cout << "world: " << world << "\n";
    std::cout << "goal " << executed->goal << ": "
              << (executed->goal_holds
                      ? "holds"
                      : absl::StrCat("false: ", absl::StrJoin(executed->false_goal, ", ")))
              << "\n";
    std::cout << (done ? "done" : "failed") << ": " << executed->account << "; "
              << executed->attempts.size()
              << (executed->attempts.size() == 1 ? " attempt, " : " attempts, ")
              << Fixed(executed->simulated_seconds) << " s simulated ("
              << Fixed(executed->wall_seconds) << " s wall)\n";
    if (video && video_status.ok()) std::cout << video->Summary() << "\n";
  }
  if (!snapshot_status.ok()) {
    std::cerr << kProgram << ": snapshots: " << snapshot_status.message() << "\n";
  }
  if (!video_status.ok()) {
    return FailWith(kProgram, video_status, roar::cli::kExitFailure);
  }
  return done ? roar::cli::kExitOk : roar::cli::kExitFailure;
}

const roar::cli::CommandRegistrar kRun(
    "run",
    "plan with substitution against ROAR, execute on the simulated arm, "
    "record the outcomes",
    &RunRun);

}  // namespace
}  // namespace roar::robot::cli
