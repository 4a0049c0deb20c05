// Videos of executions: frames (RGB images) encoded with FFmpeg's libraries into a video file
// at a fixed frame rate, and the small bitmap font that writes captions on the frames.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "roar/exec/arm.h"

namespace roar::exec {

// How a video is encoded.
struct VideoOptions {
  // Frames per second of the file (each frame lasts 1/fps seconds when played).
  int fps = 25;
  // Frame size; odd sizes are rounded down to even ones (4:2:0 chroma). Frames of another
  // size are scaled.
  int width = 640, height = 480;
  // H.264 constant rate factor (0 lossless .. 51 worst; 23 is x264's default).
  int crf = 23;
  // x264's speed preset (ultrafast, superfast, veryfast, faster, fast, medium, ...): faster
  // ones make larger files of the same quality.
  std::string preset = "superfast";
};

// Writes a video file: H.264 (libx264, else FFmpeg's MPEG-4 part 2) in the container its
// name implies (.mp4, .mkv, .mov, ...). Frames are encoded on a thread of their own while the
// caller renders the next ones. Everything goes to a temporary file beside `path` that Finish
// renames onto it: a video that was not finished leaves nothing at `path`.
class VideoWriter {
 public:
  // Opens the temporary file; INVALID_ARGUMENT for options or a name no container fits,
  // FAILED_PRECONDITION when the directory cannot be written (the message names the path).
  static absl::StatusOr<std::unique_ptr<VideoWriter>> Open(const std::string& path,
                                                           const VideoOptions& options = {});
  // Removes the temporary file unless Finish succeeded.
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // Appends one frame (copied); blocks while the encoder is several frames behind. Returns
  // the first encoding error, if any.
  absl::Status Add(const Image& frame);
  // Encodes what is queued, writes the trailer and renames the file onto its path.
  absl::Status Finish();

  // Frames added so far, the frame size and rate, and the encoder's name ("libx264").
  int64_t frames() const;
  int width() const;
  int height() const;
  int fps() const;
  const std::string& codec() const;
  // Wall seconds the encoder thread spent encoding and writing (benchmarks).
  double encode_seconds() const;

 private:
  VideoWriter();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Width in pixels of `text` written with DrawText at `scale` (a glyph is 5x7 units with one
// unit of spacing).
int TextWidth(std::string_view text, int scale);

// Writes `text` on `image` with the top-left corner at (x, y), each font unit `scale` pixels,
// in `rgb` colour, clipped to the image. Letters are drawn as capitals; characters the font
// lacks are drawn as '?'.
void DrawText(Image& image, int x, int y, std::string_view text, int scale, const uint8_t rgb[3]);

// Darkens the rows [y, y + height) of `image` to half their brightness (a band behind
// captions, so that they can be read on any background).
void ShadeBand(Image& image, int y, int height);

}  // namespace roar::exec
