// `roar-robot scene FILE`: checks a scene file and lists its objects.
#include <iomanip>
#include <iostream>

#include "command_util.h"
#include "roar/common/args.h"
#include "roar/exec/scene.h"

namespace roar::robot::cli {
namespace {

int RunScene(std::span<const std::string> args) {
  std::string file;
  bool json = false;
  roar::cli::ArgParser p("roar-robot scene", "FILE [--json]",
                         "Checks a scene file (*.scene.json) and lists its objects.");
  p.Positional("FILE", &file, "the scene file")
      .Flag("json", &json, "print the parsed scene as JSON");
  if (auto code = p.ParseOrExit(args)) return *code;
  auto scene = exec::LoadScene(file);
  if (!scene.ok()) {
    std::cerr << "roar-robot scene: " << scene.status().message() << "\n";
    return scene.status().code() == absl::StatusCode::kNotFound ? roar::cli::kExitNotFound
                                                                : roar::cli::kExitFailure;
  }
  if (json) {
    std::cout << exec::SceneToJson(*scene);
    return roar::cli::kExitOk;
  }
  std::cout << (scene->name.empty() ? file : scene->name) << ": " << scene->objects.size()
            << " objects\n";
  std::cout << std::left << std::setw(16) << "name" << std::setw(16) << "category"
            << "position\n";
  for (const auto& o : scene->objects) {
    std::cout << std::setw(16) << o.name << std::setw(16) << o.category << std::fixed
              << std::setprecision(3) << o.pose.position[0] << " " << o.pose.position[1] << " "
              << o.pose.position[2] << "\n";
  }
  return roar::cli::kExitOk;
}

const roar::cli::CommandRegistrar kScene("scene", "check a scene file and list its objects",
                                         &RunScene);

}  // namespace
}  // namespace roar::robot::cli
