// The registry of arm backends, and what a backend without a camera answers.
#include "roar/exec/arm.h"

#include <utility>

#include "roar/common/registry.h"
#include "roar/common/status.h"

namespace roar::exec {
namespace {

// Lives in a function so that registrars in other .cc files can use it at
// static-initialisation time; never destroyed.
common::Registry<ArmFactory>& Backends() {
  static auto* registry = new common::Registry<ArmFactory>("arm backend");
  return *registry;
}

}  // namespace

ArmRegistrar::ArmRegistrar(std::string name, ArmFactory factory) {
  common::Registrar<ArmFactory>(Backends(), std::move(name), "", std::move(factory));
}

absl::StatusOr<std::unique_ptr<ArmBackend>> CreateArm(std::string_view name, const Scene& scene,
                                                      const ArmOptions& options) {
  ROAR_ASSIGN_OR_RETURN(const auto* entry, Backends().Find(name));
  return entry->value(scene, options);
}

absl::StatusOr<Image> ArmBackend::Snapshot(const CameraView&) {
  return absl::UnimplementedError("this arm backend takes no snapshots");
}

absl::StatusOr<ReachCheck> ArmBackend::CheckReach(const Pose&) const {
  return absl::UnimplementedError("this arm backend cannot check reachability");
}

std::vector<std::string> ArmBackendNames() { return Backends().Names(); }

}  // namespace roar::exec
