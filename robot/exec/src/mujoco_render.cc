// OSMesa context, MuJoCo scene and render context; one frame per Render call, read back and
// flipped so that rows run from the top.
#include "mujoco_render.h"

#include <GL/osmesa.h>

#include <algorithm>
#include <cstring>
#include <vector>

namespace roar::exec {

struct OffscreenRenderer::Gl {
  OSMesaContext context = nullptr;
  // The window framebuffer OSMesa draws into; MuJoCo renders into its own offscreen buffer.
  std::vector<unsigned char> window;
  int width = 0, height = 0;
  mjvScene scene;
  mjvOption option;
  mjrContext render;
  bool made = false;

  ~Gl() {
    if (made) {
      // GL objects are freed in their own context, which another renderer may have replaced.
      OSMesaMakeCurrent(context, window.data(), GL_UNSIGNED_BYTE, width, height);
      mjr_freeContext(&render);
      mjv_freeScene(&scene);
    }
    if (context != nullptr) OSMesaDestroyContext(context);
  }
};

absl::StatusOr<std::unique_ptr<OffscreenRenderer>> OffscreenRenderer::Create(const mjModel* model,
                                                                           bool draft) {
  std::unique_ptr<OffscreenRenderer> r(new OffscreenRenderer());
  r->gl_ = std::make_unique<Gl>();
  Gl& gl = *r->gl_;
  gl.width = std::max(1, model->vis.global.offwidth);
  gl.height = std::max(1, model->vis.global.offheight);
  gl.context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (gl.context == nullptr) return absl::InternalError("OSMesa cannot create a GL context");
  gl.window.assign(static_cast<size_t>(gl.width) * gl.height * 4, 0);
  if (!OSMesaMakeCurrent(gl.context, gl.window.data(), GL_UNSIGNED_BYTE, gl.width, gl.height)) {
    return absl::InternalError("OSMesa cannot make its GL context current");
  }
  mjv_defaultScene(&gl.scene);
  mjv_defaultOption(&gl.option);
  mjr_defaultContext(&gl.render);
  mjv_makeScene(model, &gl.scene, 2000);
  if (draft) {
    // The context reads its buffers' sizes from the model: a shallow copy (the same arrays)
    // with no multisampling and no shadow map.
    mjModel quick = *model;
    quick.vis.quality.offsamples = 0;
    quick.vis.quality.shadowsize = 0;
    mjr_makeContext(&quick, &gl.render, mjFONTSCALE_100);
    gl.scene.flags[mjRND_SHADOW] = 0;
    gl.scene.flags[mjRND_REFLECTION] = 0;
  } else {
    mjr_makeContext(model, &gl.render, mjFONTSCALE_100);
  }
  gl.made = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &gl.render);
  if (gl.render.currentBuffer != mjFB_OFFSCREEN) {
    return absl::InternalError("MuJoCo has no offscreen buffer in this GL context");
  }
  return r;
}

OffscreenRenderer::~OffscreenRenderer() = default;

absl::StatusOr<Image> OffscreenRenderer::Render(const mjModel* model, mjData* data,
                                                const CameraView& view) {
  Gl& gl = *gl_;
  if (!OSMesaMakeCurrent(gl.context, gl.window.data(), GL_UNSIGNED_BYTE, gl.width, gl.height)) {
    return absl::InternalError("OSMesa cannot make its GL context current");
  }
  mjr_setBuffer(mjFB_OFFSCREEN, &gl.render);
  mjvCamera camera;
  mjv_defaultCamera(&camera);
  camera.type = mjCAMERA_FREE;
  for (int k = 0; k < 3; ++k) camera.lookat[k] = view.lookat[k];
  camera.distance = view.distance;
  camera.azimuth = view.azimuth;
  camera.elevation = view.elevation;
  mjv_updateScene(model, data, &gl.option, nullptr, &camera, mjCAT_ALL, &gl.scene);
  Image image;
  image.width = std::clamp(view.width > 0 ? view.width : gl.render.offWidth, 1, gl.render.offWidth);
  image.height =
      std::clamp(view.height > 0 ? view.height : gl.render.offHeight, 1, gl.render.offHeight);
  mjrRect viewport = {0, 0, image.width, image.height};
  mjr_render(viewport, &gl.scene, &gl.render);
  std::vector<unsigned char> bottom_up(static_cast<size_t>(image.width) * image.height * 3);
  mjr_readPixels(bottom_up.data(), nullptr, viewport, &gl.render);
  image.rgb.resize(bottom_up.size());
  size_t row = static_cast<size_t>(image.width) * 3;
  for (int y = 0; y < image.height; ++y) {
    std::memcpy(image.rgb.data() + y * row, bottom_up.data() + (image.height - 1 - y) * row, row);
  }
  return image;
}

}  // namespace roar::exec
