// The registry of arm backends, and what a backend without a camera answers.
#include "roar/exec/arm.h"

#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace roar::exec {
namespace {

std::map<std::string, ArmFactory>& Registry() {
  static std::map<std::string, ArmFactory> registry;
  return registry;
}

}  // namespace

ArmRegistrar::ArmRegistrar(std::string name, ArmFactory factory) {
  Registry().emplace(std::move(name), std::move(factory));
}

absl::StatusOr<std::unique_ptr<ArmBackend>> CreateArm(std::string_view name, const Scene& scene,
                                                      const ArmOptions& options) {
  auto it = Registry().find(std::string(name));
  if (it == Registry().end()) {
    return absl::NotFoundError(absl::StrCat("no arm backend '", std::string(name), "' (known: ",
                                            absl::StrJoin(ArmBackendNames(), ", "), ")"));
  }
  return it->second(scene, options);
}

absl::StatusOr<Image> ArmBackend::Snapshot(const CameraView&) {
  return absl::UnimplementedError("this arm backend takes no snapshots");
}

absl::StatusOr<ReachCheck> ArmBackend::CheckReach(const Pose&) const {
  return absl::UnimplementedError("this arm backend cannot check reachability");
}

std::vector<std::string> ArmBackendNames() {
  std::vector<std::string> names;
  for (const auto& [name, factory] : Registry()) names.push_back(name);
  return names;
}

}  // namespace roar::exec
