// Headless MuJoCo rendering: an EGL context on Mesa's surfaceless platform
// (software llvmpipe, no display or GPU needed) and MuJoCo's offscreen
// framebuffer, so episodes can be filmed on a server (`dehp eval --video`).
// One renderer per thread: its GL context is current on the thread that
// created it, and every call must come from that thread.
#ifndef DEHP_ACTOR_RENDER_OFFSCREEN_RENDERER_H_
#define DEHP_ACTOR_RENDER_OFFSCREEN_RENDERER_H_

#include <mujoco/mujoco.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace dehp::actor {

struct Overlay {
  std::string left, right;    // text columns in the top-left corner ('\n' between lines)
  float bar_fraction = 0.0f;  // a bar along the bottom edge, 0..1 of the width
  std::array<float, 3> bar_rgb = {0, 0, 0};
};

class OffscreenRenderer {
 public:
  // FAILED_PRECONDITION (naming what to install) when no EGL display or GL
  // context can be had. The model is copied (its offscreen size is set).
  static absl::StatusOr<std::unique_ptr<OffscreenRenderer>> Create(const mjModel* model, int width,
                                                                   int height);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }

  // The scene of `data` (of the model given to Create) from a fixed camera
  // aimed, at the first call, at the mean of the free and mocap bodies (the
  // task's objects), or at the model's centre without any: RGB, rows top to bottom, width * height
  // * 3.
  void Render(const mjData* data, const Overlay* overlay, std::vector<uint8_t>* rgb);

 private:
  OffscreenRenderer() = default;

  int width_ = 0, height_ = 0;
  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  mjModel* model_ = nullptr;
  mjvScene scene_;
  mjvCamera camera_;
  mjvOption option_;
  mjrContext context_gl_;
  bool made_ = false;
  bool aimed_ = false;  // the camera's lookat is set at the first Render
  std::vector<uint8_t> flipped_;
};

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_RENDER_OFFSCREEN_RENDERER_H_
