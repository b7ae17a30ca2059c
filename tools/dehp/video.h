// `dehp eval --video=N`: N episodes of one env, rendered headless
// (actor/render/offscreen_renderer.h) with an overlay of the step, the stages
// done and the executed h of the current chunk (a bar coloured by h), encoded
// as MP4 by ffmpeg, plus a contact sheet PNG of the first episode.
#ifndef DEHP_TOOLS_DEHP_VIDEO_H_
#define DEHP_TOOLS_DEHP_VIDEO_H_

#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "actor/rollout.h"
#include "actor/task.h"
#include "common/diffusion/policy.h"

namespace dehp::cli {

struct VideoOptions {
  int episodes = 1;
  uint64_t seed = 1;  // the env's streams: DomainSeed(seed, kEval), as evaluation seed 0
  int width = 480, height = 360;
  int fps = 25;
  double gamma = 0.99;
  std::string stem;  // writes STEM_ep0.mp4 ... and STEM_sheet.png
};

// An MP4 file encoded by ffmpeg (libx264, yuv420p) from RGB frames piped to
// it. FAILED_PRECONDITION when ffmpeg is not on the PATH.
class Mp4Writer {
 public:
  static absl::StatusOr<std::unique_ptr<Mp4Writer>> Open(const std::string& path, int width,
                                                         int height, int fps);
  ~Mp4Writer();  // without Close(): stops ffmpeg, leaves no file behind
  // rgb: width * height * 3 bytes, rows top to bottom.
  absl::Status Write(const std::vector<uint8_t>& rgb);
  absl::Status Close();

 private:
  Mp4Writer() = default;
  std::string path_;
  FILE* pipe_ = nullptr;
  size_t frame_bytes_ = 0;
  bool ok_ = true;
};

// One RGB image as PNG (through ffmpeg).
absl::Status WritePng(const std::string& path, int width, int height,
                      const std::vector<uint8_t>& rgb);

// A contact sheet: 12 of the frames, evenly spaced, at half size, 4 x 3.
absl::Status WriteContactSheet(const std::string& path, int width, int height,
                               const std::vector<std::vector<uint8_t>>& frames);

// Appends the written paths to *written.
absl::Status WriteVideos(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                         const std::function<std::unique_ptr<actor::HorizonPolicy>()>& make_horizon,
                         const VideoOptions& options, std::vector<std::string>* written);

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_VIDEO_H_
