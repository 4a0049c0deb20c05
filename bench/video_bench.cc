// Video benchmark: a simulated execution (the salad's experiment 1, its five steps one after
// another on one arm, 50 s simulated) run without a video and with one (roar-robot's --video:
// frames rendered offscreen every 1/fps simulated seconds, captioned, encoded with FFmpeg on their
// own thread), side by side in the same run. Prints a Markdown table: the wall time of each, what
// rendering and encoding took, and the ratio of encoding to the simulation without video.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "roar/common/args.h"
#include "roar/exec/action_library.h"
#include "roar/exec/arm.h"
#include "roar/exec/execution_video.h"
#include "roar/exec/executor.h"

namespace {

using namespace roar::exec;  // NOLINT: a program, not a header
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Measured {
  double simulated = 0, wall = 0, render = 0, encode = 0;
  double bytes = 0;
};

// Runs `actions` one after another on a new arm of `scene`; films them into `video` unless
// empty.
absl::StatusOr<Measured> Run(const Scene& scene, const ActionLibrary& library,
                             const std::vector<std::string>& actions, const std::string& video,
                             const VideoOptions& options) {
  auto arm = CreateArm("mujoco", scene);
  if (!arm.ok()) return arm.status();
  ExecutorOptions exec_options;
  std::unique_ptr<ExecutionVideo> film;
  if (!video.empty()) {
    auto opened = ExecutionVideo::Open(video, options);
    if (!opened.ok()) return opened.status();
    film = std::move(*opened);
    film->Attach(arm->get());
    exec_options.on_control_step = [&](const StepProgress& p) { film->OnControlStep(p); };
  }
  Executor executor(library, **arm, exec_options);
  Measured m;
  double t0 = (*arm)->time();
  auto start = Clock::now();
  for (size_t i = 0; i < actions.size(); ++i) {
    auto call = ParseActionCall(actions[i]);
    if (!call.ok()) return call.status();
    if (film) {
      film->SetTitle("step " + std::to_string(i + 1) + "/" + std::to_string(actions.size()) + " " +
                     actions[i]);
    }
    ExecutionReport report = executor.Execute(*call);
    if (!report.status.ok()) return report.status;
  }
  if (film) {
    film->End("ActionDone");
    if (absl::Status s = film->Finish(); !s.ok()) return s;
    m.render = film->render_seconds();
    m.encode = film->encode_seconds();
  }
  m.wall = Since(start);
  m.simulated = (*arm)->time() - t0;
  if (film) m.bytes = static_cast<double>(std::filesystem::file_size(video));
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 3, fps = 25;
  std::string sizes = "640x480,320x240", out_dir = std::filesystem::temp_directory_path().string();
  std::string presets = "superfast";
  std::string steps =
      "pick_place(cucumber,hand,table,board);cut(cucumber,knife,board);"
      "pour(dressing,hand,bottle,bowl);drop(cucumber,hand,board,bowl);stir(bowl,spoon)";
  std::string scene_file =
      std::string(ROAR_SOURCE_DIR) + "/robot/scenarios/salad/experiment1.scene.json";
  roar::cli::ArgParser p("roar-bench-video", "[--runs N] [--fps N] [--sizes WxH,...]",
                         "Benchmarks filming a simulated execution against running it without a "
                         "video.");
  p.Option("runs", &runs, "N", "repetitions of each measurement")
      .Option("fps", &fps, "N", "video frames per simulated second")
      .Option("sizes", &sizes, "LIST", "frame sizes to measure")
      .Option("presets", &presets, "LIST",
              "x264 presets to measure (default superfast, the default)")
      .Option("steps", &steps, "A;B;...", "the actions executed one after another")
      .Option("scene", &scene_file, "FILE", "their scene (default the salad's experiment 1)")
      .Option("out", &out_dir, "DIR", "where the videos are written (and removed)");
  if (auto exit_code = p.ParseMain(argc, argv)) return *exit_code;
  auto library = ActionLibrary::Load();
  auto scene = LoadScene(scene_file);
  std::vector<std::string> actions = absl::StrSplit(steps, ';');
  std::string action = "salad experiment 1, " + std::to_string(actions.size()) + " steps";
  if (!library.ok() || !scene.ok()) {
    std::cerr << (library.ok() ? scene.status() : library.status()) << "\n";
    return 1;
  }
  std::printf(
      "| run | simulated s | wall s | render s | encode s (own thread) | video MiB | encode / "
      "simulation without video | wall with / without video |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  std::vector<std::pair<std::string, std::string>> cases;
  for (const std::string& size : std::vector<std::string>(absl::StrSplit(sizes, ','))) {
    for (const std::string& preset : std::vector<std::string>(absl::StrSplit(presets, ','))) {
      cases.emplace_back(size, preset);
    }
  }
  for (const auto& [size, preset] : cases) {
    VideoOptions options;
    options.fps = fps;
    options.preset = preset;
    size_t x = size.find('x');
    if (x == std::string::npos || !absl::SimpleAtoi(size.substr(0, x), &options.width) ||
        !absl::SimpleAtoi(size.substr(x + 1), &options.height)) {
      std::cerr << "--sizes: '" << size << "' is not WxH\n";
      return 2;
    }
    Measured plain, filmed;
    std::string video = out_dir + "/roar-bench-video.mp4";
    for (int r = 0; r < runs; ++r) {
      auto a = Run(*scene, *library, actions, "", options);
      auto b = Run(*scene, *library, actions, video, options);
      if (!a.ok() || !b.ok()) {
        std::cerr << (a.ok() ? b.status() : a.status()) << "\n";
        return 1;
      }
      plain.simulated += a->simulated / runs;
      plain.wall += a->wall / runs;
      filmed.simulated += b->simulated / runs;
      filmed.wall += b->wall / runs;
      filmed.render += b->render / runs;
      filmed.encode += b->encode / runs;
      filmed.bytes = b->bytes;
      std::filesystem::remove(video);
    }
    std::printf("| %s without video | %.2f | %.3f | | | | | |\n", action.c_str(), plain.simulated,
                plain.wall);
    std::printf(
        "| %s, video %s at %d fps (%s) | %.2f | %.3f | %.3f | %.3f | %.2f | **%.2f** | %.2f |\n",
        action.c_str(), size.c_str(), fps, preset.c_str(), filmed.simulated, filmed.wall,
        filmed.render, filmed.encode, filmed.bytes / 1048576.0, filmed.encode / plain.wall,
        filmed.wall / plain.wall);
  }
  return 0;
}
