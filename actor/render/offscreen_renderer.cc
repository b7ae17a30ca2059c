#include "actor/render/offscreen_renderer.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstring>

#include "absl/strings/str_cat.h"

namespace dehp::actor {
namespace {

absl::Status Unavailable(const std::string& what) {
  return absl::FailedPreconditionError(absl::StrCat(
      "offscreen rendering: ", what, " (EGL error 0x", absl::Hex(eglGetError()),
      "); it needs Mesa's EGL (Debian: libegl1 libegl-mesa0, installed by tools/setup.sh)"));
}

}  // namespace

absl::StatusOr<std::unique_ptr<OffscreenRenderer>> OffscreenRenderer::Create(const mjModel* model,
                                                                             int width,
                                                                             int height) {
  if (width < 16 || height < 16 || width > 4096 || height > 4096) {
    return absl::InvalidArgumentError("offscreen rendering: width and height must be 16..4096");
  }
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_display == nullptr) return Unavailable("no eglGetPlatformDisplayEXT");
  EGLDisplay display = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (display == EGL_NO_DISPLAY) return Unavailable("no surfaceless EGL display");
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display, &major, &minor)) return Unavailable("eglInitialize failed");
  const EGLint config_attribs[] = {EGL_RED_SIZE,
                                   8,
                                   EGL_GREEN_SIZE,
                                   8,
                                   EGL_BLUE_SIZE,
                                   8,
                                   EGL_ALPHA_SIZE,
                                   8,
                                   EGL_DEPTH_SIZE,
                                   24,
                                   EGL_STENCIL_SIZE,
                                   8,
                                   EGL_RENDERABLE_TYPE,
                                   EGL_OPENGL_BIT,
                                   EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  eglChooseConfig(display, config_attribs, &config, 1, &configs);
  if (!eglBindAPI(EGL_OPENGL_API)) return Unavailable("no desktop OpenGL in EGL");
  EGLContext context =
      eglCreateContext(display, configs > 0 ? config : nullptr, EGL_NO_CONTEXT, nullptr);
  if (context == EGL_NO_CONTEXT) return Unavailable("cannot create an OpenGL context");
  if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
    eglDestroyContext(display, context);
    return Unavailable("cannot make the context current (surfaceless)");
  }
  std::unique_ptr<OffscreenRenderer> r(new OffscreenRenderer());
  r->width_ = width;
  r->height_ = height;
  r->display_ = display;
  r->context_ = context;
  r->model_ = mj_copyModel(nullptr, model);
  r->model_->vis.global.offwidth = width;
  r->model_->vis.global.offheight = height;
  // The task models have no lights of their own: a brighter headlight.
  for (int i = 0; i < 3; ++i) {
    r->model_->vis.headlight.ambient[i] = 0.45f;
    r->model_->vis.headlight.diffuse[i] = 0.6f;
  }
  mjv_defaultScene(&r->scene_);
  mjv_defaultCamera(&r->camera_);
  mjv_defaultOption(&r->option_);
  mjr_defaultContext(&r->context_gl_);
  mjv_makeScene(r->model_, &r->scene_, 2000);
  mjr_makeContext(r->model_, &r->context_gl_, mjFONTSCALE_150);
  r->made_ = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &r->context_gl_);
  if (r->context_gl_.currentBuffer != mjFB_OFFSCREEN) {
    return absl::FailedPreconditionError("offscreen rendering: no offscreen framebuffer");
  }
  // A fixed three-quarter view of the whole scene.
  r->camera_.type = mjCAMERA_FREE;
  for (int i = 0; i < 3; ++i) r->camera_.lookat[i] = model->stat.center[i];
  r->camera_.distance = 0.6 * model->stat.extent;
  r->camera_.azimuth = 150;
  r->camera_.elevation = -35;
  return r;
}

OffscreenRenderer::~OffscreenRenderer() {
  if (made_) {
    mjr_freeContext(&context_gl_);
    mjv_freeScene(&scene_);
  }
  if (model_ != nullptr) mj_deleteModel(model_);
  if (context_ != nullptr) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
  }
}

void OffscreenRenderer::Render(const mjData* data, const Overlay* overlay,
                               std::vector<uint8_t>* rgb) {
  const mjrRect viewport = {0, 0, width_, height_};
  if (!aimed_) {
    // Aim at the task's objects (free or mocap bodies: pegs, holes), not at
    // the model's centre, which the arm dominates.
    double sum[3] = {0, 0, 0};
    int n = 0;
    for (int b = 1; b < model_->nbody; ++b) {
      const int j = model_->body_jntadr[b];
      const bool free = model_->body_jntnum[b] > 0 && model_->jnt_type[j] == mjJNT_FREE;
      if (!free && model_->body_mocapid[b] < 0) continue;
      for (int i = 0; i < 3; ++i) sum[i] += data->xpos[3 * b + i];
      ++n;
    }
    if (n > 0) {
      for (int i = 0; i < 3; ++i) camera_.lookat[i] = sum[i] / n;
    }
    aimed_ = true;
  }
  // mjv_updateScene takes a non-const mjData; it only reads it.
  mjv_updateScene(model_, const_cast<mjData*>(data), &option_, nullptr, &camera_, mjCAT_ALL,
                  &scene_);
  mjr_render(viewport, &scene_, &context_gl_);
  if (overlay != nullptr) {
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, overlay->left.c_str(),
                overlay->right.c_str(), &context_gl_);
    const int bar = static_cast<int>(overlay->bar_fraction * width_);
    if (bar > 0) {
      const mjrRect r = {0, 0, bar, std::max(4, height_ / 40)};
      mjr_rectangle(r, overlay->bar_rgb[0], overlay->bar_rgb[1], overlay->bar_rgb[2], 1.0f);
    }
  }
  const size_t row = static_cast<size_t>(width_) * 3;
  flipped_.resize(row * height_);
  mjr_readPixels(flipped_.data(), nullptr, viewport, &context_gl_);
  rgb->resize(row * height_);
  for (int y = 0; y < height_; ++y) {  // GL's rows run bottom to top
    std::memcpy(rgb->data() + row * y, flipped_.data() + row * (height_ - 1 - y), row);
  }
}

}  // namespace dehp::actor
