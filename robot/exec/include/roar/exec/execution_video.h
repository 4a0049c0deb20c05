// An execution filmed: frames of an arm's world taken as the FSM executor runs, captioned
// with the step and the SEC column, written with VideoWriter.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "roar/exec/arm.h"
#include "roar/exec/executor.h"
#include "roar/exec/video.h"

namespace roar::exec {

// Films an arm's world into a video file as an execution runs: a frame every 1/fps seconds of
// simulated time, rendered as the snapshots are, captioned with the step and SEC column.
class ExecutionVideo {
 public:
  // Opens the video file (see VideoWriter::Open: a temporary file beside `path`, renamed by
  // Finish); an error names what is wrong (INVALID_ARGUMENT, FAILED_PRECONDITION).
  static absl::StatusOr<std::unique_ptr<ExecutionVideo>> Open(const std::string& path,
                                                              const VideoOptions& options);

  // The arm whose world is filmed (frames are taken only once one is attached).
  void Attach(ArmBackend* arm) { arm_ = arm; }
  // The caption's first line from now on, e.g. "step 2/5 cut(cucumber,knife,board)".
  void SetTitle(std::string title) { title_ = std::move(title); }
  // After each control step: adds the frames due by `progress.time` (simulated seconds; one
  // every 1/fps), the caption's second line naming the SEC column and primitive.
  void OnControlStep(const StepProgress& progress);
  // Adds one more second of the world as it is now, captioned `ending` ("done", "failed"),
  // and detaches the arm (call it while the arm still exists).
  void End(const std::string& ending);
  // Finishes the file; the first error of any frame otherwise.
  absl::Status Finish();

  // "video FILE: N frames at F fps (WxH, CODEC), S s" for the command's output.
  std::string Summary() const;
  // Wall seconds spent rendering frames and encoding them (the benchmark's split).
  double render_seconds() const { return render_seconds_; }
  double encode_seconds() const { return writer_->encode_seconds(); }

 private:
  ExecutionVideo(std::unique_ptr<VideoWriter> writer, std::string path);
  // Renders the world now with the caption and adds it `copies` times.
  void AddFrame(const std::string& line2, int copies);

  std::unique_ptr<VideoWriter> writer_;
  std::string path_;
  ArmBackend* arm_ = nullptr;
  CameraView view_;
  std::string title_;
  double next_time_ = -1;
  double last_time_ = 0;
  absl::Status status_;
  double render_seconds_ = 0;
};

}  // namespace roar::exec
