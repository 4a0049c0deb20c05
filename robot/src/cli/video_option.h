// --video FILE (with --video-fps and --video-size) of `roar-robot run` and `roar-robot exec`:
// the simulation filmed offscreen (exec::ExecutionVideo).
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "roar/common/args.h"
#include "roar/exec/execution_video.h"

namespace roar::robot::cli {

// The video flags as parsed.
struct VideoFlags {
  std::string path;
  int fps = 25;
  std::string size;
};

// Adds --video, --video-fps and --video-size to a command.
void AddVideoOptions(roar::cli::ArgParser& p, VideoFlags* flags);

// Checks the flags and opens the video; an error names what is wrong.
absl::StatusOr<std::unique_ptr<exec::ExecutionVideo>> OpenVideo(const VideoFlags& flags);

}  // namespace roar::robot::cli
