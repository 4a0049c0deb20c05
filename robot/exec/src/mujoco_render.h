// Offscreen rendering of a MuJoCo world through OSMesa (software OpenGL, no display needed).
#pragma once

#include <mujoco/mujoco.h>

#include <memory>

#include "absl/status/statusor.h"
#include "roar/exec/arm.h"

namespace roar::exec {

// Renders frames of one model into its offscreen buffer (`<visual><global offwidth offheight>`
// sets the largest size). Owns an OSMesa context; use it from one thread at a time.
class OffscreenRenderer {
 public:
  // A renderer for `model`; INTERNAL when no OpenGL context can be made. A draft renderer
  // draws without shadows, reflections and multisampling (CameraView::draft).
  static absl::StatusOr<std::unique_ptr<OffscreenRenderer>> Create(const mjModel* model,
                                                                   bool draft = false);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  // The world in `data` seen from `view` (size 0: the model's offscreen size; larger sizes
  // are clamped to it).
  absl::StatusOr<Image> Render(const mjModel* model, mjData* data, const CameraView& view);

 private:
  OffscreenRenderer() = default;
  struct Gl;
  std::unique_ptr<Gl> gl_;
};

}  // namespace roar::exec
