// The frames of an execution video: rendered offscreen, captioned, handed to VideoWriter.
#include "roar/exec/execution_video.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "absl/strings/str_cat.h"

namespace roar::exec {

absl::StatusOr<std::unique_ptr<ExecutionVideo>> ExecutionVideo::Open(const std::string& path,
                                                                     const VideoOptions& options) {
  auto writer = VideoWriter::Open(path, options);
  if (!writer.ok()) return writer.status();
  return std::unique_ptr<ExecutionVideo>(new ExecutionVideo(std::move(*writer), path));
}

ExecutionVideo::ExecutionVideo(std::unique_ptr<VideoWriter> writer, std::string path)
    : writer_(std::move(writer)), path_(std::move(path)) {
  view_.width = writer_->width();
  view_.height = writer_->height();
  view_.draft = true;  // a frame every 40 ms of simulated time: shadows would cost ten times more
}

void ExecutionVideo::AddFrame(const std::string& line2, int copies) {
  if (arm_ == nullptr || !status_.ok()) return;
  auto start = std::chrono::steady_clock::now();
  auto image = arm_->Snapshot(view_);
  if (!image.ok()) {
    status_ = image.status();
    return;
  }
  // Two caption lines on a darkened band at the top; the font scales with the frame.
  int scale = std::max(1, image->width / 320);
  int line = 9 * scale;
  ShadeBand(*image, 0, 2 * line + 3 * scale);
  static constexpr uint8_t kWhite[3] = {255, 255, 255};
  static constexpr uint8_t kYellow[3] = {255, 220, 90};
  DrawText(*image, 2 * scale, 2 * scale, title_, scale, kWhite);
  DrawText(*image, 2 * scale, 2 * scale + line, line2, scale, kYellow);
  render_seconds_ +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (int k = 0; k < copies && status_.ok(); ++k) status_ = writer_->Add(*image);
}

void ExecutionVideo::OnControlStep(const StepProgress& progress) {
  last_time_ = progress.time;
  double period = 1.0 / writer_->fps();
  if (next_time_ < 0) next_time_ = progress.time;
  if (progress.time + 1e-9 < next_time_) return;
  int due = 0;
  while (progress.time + 1e-9 >= next_time_) {
    ++due;
    next_time_ += period;
  }
  char t[32];
  std::snprintf(t, sizeof t, "%.2f", progress.time);
  std::string line2 = absl::StrCat("SEC column ", progress.column, "/", progress.columns);
  if (!progress.primitive.empty()) absl::StrAppend(&line2, " ", std::string(progress.primitive));
  absl::StrAppend(&line2, "  t=", t, " s");
  AddFrame(line2, due);
}

void ExecutionVideo::End(const std::string& ending) {
  char t[32];
  std::snprintf(t, sizeof t, "%.2f", last_time_);
  AddFrame(absl::StrCat(ending, "  t=", t, " s"), writer_->fps());
  arm_ = nullptr;
}

absl::Status ExecutionVideo::Finish() {
  if (!status_.ok()) return status_;
  return writer_->Finish();
}

std::string ExecutionVideo::Summary() const {
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, "%.2f",
                static_cast<double>(writer_->frames()) / writer_->fps());
  return absl::StrCat("video ", path_, ": ", writer_->frames(), " frames at ", writer_->fps(),
                      " fps (", writer_->width(), "x", writer_->height(), ", ", writer_->codec(),
                      "), ", seconds, " s");
}

}  // namespace roar::exec
