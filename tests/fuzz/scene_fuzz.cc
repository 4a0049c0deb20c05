// libFuzzer target: the scene-file parser (JSON), and printing what it read.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "roar/exec/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  auto scene = roar::exec::ParseScene(text, "fuzz.scene.json");
  if (scene.ok()) {
    // What was read prints, and reads back the same.
    std::string json = roar::exec::SceneToJson(*scene);
    auto again = roar::exec::ParseScene(json, "fuzz-again.scene.json");
    if (!again.ok() || again->objects.size() != scene->objects.size()) __builtin_trap();
  }
  return 0;
}
