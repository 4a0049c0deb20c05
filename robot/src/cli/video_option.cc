// The video flags of `roar-robot run` and `roar-robot exec`.
#include "video_option.h"

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace roar::robot::cli {

void AddVideoOptions(roar::cli::ArgParser& p, VideoFlags* flags) {
  p.Option("video", &flags->path, "FILE",
           "film the simulation into FILE (H.264 in MP4), captioned with the step and SEC column")
      .Option("video-fps", &flags->fps, "N",
              "frames per second of simulated time in the video (default 25)")
      .Option("video-size", &flags->size, "WxH", "video frame size (default 640x480)");
}

absl::StatusOr<std::unique_ptr<exec::ExecutionVideo>> OpenVideo(const VideoFlags& flags) {
  exec::VideoOptions options;
  options.fps = flags.fps;
  if (!flags.size.empty()) {
    size_t x = flags.size.find('x');
    if (x == std::string::npos || !absl::SimpleAtoi(flags.size.substr(0, x), &options.width) ||
        !absl::SimpleAtoi(flags.size.substr(x + 1), &options.height)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--video-size '", flags.size, "': expected WIDTHxHEIGHT, e.g. 640x480"));
    }
  }
  return exec::ExecutionVideo::Open(flags.path, options);
}

}  // namespace roar::robot::cli
