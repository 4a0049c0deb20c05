// The data files built into roar::exec (robot/actions/*.action.json, robot/models/*), generated
// by roar_embed_files in robot/exec/CMakeLists.txt.
#pragma once

#include <optional>
#include <span>
#include <string_view>

namespace roar::exec::embedded {

// One built-in file: its name (without directory) and its text.
struct EmbeddedFile {
  std::string_view name;
  std::string_view text;
};

// Every built-in file.
std::span<const EmbeddedFile> files();

}  // namespace roar::exec::embedded
