// `dehp eval --video=N`: N episodes of one env, rendered headless
// (actor/render/offscreen_renderer.h) with an overlay of the step, the stages
// done and the executed h of the current chunk (a bar coloured by h), encoded
// as MP4 by ffmpeg, plus a contact sheet PNG of the first episode.
#ifndef DEHP_TOOLS_DEHP_VIDEO_H_
#define DEHP_TOOLS_DEHP_VIDEO_H_

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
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

// Appends the written paths to *written.
absl::Status WriteVideos(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                         const std::function<std::unique_ptr<actor::HorizonPolicy>()>& make_horizon,
                         const VideoOptions& options, std::vector<std::string>* written);

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_VIDEO_H_
