// dehp replay: validate a demonstration file, print what it holds, and film
// one demo from its recorded MuJoCo states (no re-simulation: each frame is
// the state as collected).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/mujoco_util.h"
#include "actor/render/offscreen_renderer.h"
#include "actor/task.h"
#include "common/dataset/demo_file.h"
#include "google/protobuf/text_format.h"
#include "tools/dehp/command.h"
#include "tools/dehp/flags.h"
#include "tools/dehp/video.h"

ABSL_FLAG(int, demo, 0, "replay: which demo (data/demo_N) to film");
ABSL_DECLARE_FLAG(std::string, video);
ABSL_DECLARE_FLAG(std::string, video_size);

namespace dehp::cli {
namespace {

void PrintSummary(const std::string& path, const DemoSet& set) {
  int64_t successes = 0;
  for (const Demo& d : set.demos) successes += d.success;
  auto task = set.attrs.find("task");
  std::printf("%s: %zu demos, %lld steps (%lld successful), task %s\n", path.c_str(),
              set.demos.size(), static_cast<long long>(set.total_samples()),
              static_cast<long long>(successes),
              task == set.attrs.end() ? "(not recorded)" : task->second.c_str());
  std::printf("  actions: %d\n  observation: %d", set.action_dim, set.obs_dim);
  if (set.obs_keys.empty()) {
    std::printf(" (one flat array: the older layout)\n");
  } else {
    std::printf(" =");
    for (const ObsKey& k : set.obs_keys) std::printf(" %s(%d)", k.name.c_str(), k.size);
    std::printf("\n");
  }
  std::printf("  states: %s\n", set.state_dim > 0 ? absl::StrCat(set.state_dim, " per step").c_str()
                                                  : "none (the file cannot be replayed)");
  std::printf("  next_obs: %s\n", set.demos[0].final_obs.empty() ? "no" : "yes");
}

// The task the demos were collected on, from the file's task_config (or, in
// the older layout, env_args) attribute.
absl::StatusOr<std::unique_ptr<actor::Task>> TaskOfFile(const std::string& path,
                                                        const DemoSet& set) {
  auto it = set.attrs.find("task_config");
  if (it == set.attrs.end()) it = set.attrs.find("env_args");
  if (it == set.attrs.end() || absl::StartsWith(it->second, "{")) {
    return absl::FailedPreconditionError(absl::StrCat(
        "'", path, "' records no task_config attribute, so its task cannot be rebuilt"));
  }
  v1::TaskConfig config;
  if (!google::protobuf::TextFormat::ParseFromString(it->second, &config)) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", path, "': its task_config attribute is not a TaskConfig"));
  }
  return actor::MakeTask(config);
}

absl::Status Run(const std::vector<std::string>& args) {
  if (args.size() != 2) {
    return absl::InvalidArgumentError(
        "usage: dehp replay DEMOS.h5 [--demo=N --video=OUT.mp4] (see `dehp replay --help`)");
  }
  const std::string path = args[1];
  absl::StatusOr<DemoSet> set = ReadDemos(path);
  if (!set.ok()) return set.status();
  PrintSummary(path, *set);
  const std::string video = absl::GetFlag(FLAGS_video);
  if (video.empty()) return absl::OkStatus();
  const int n = absl::GetFlag(FLAGS_demo);
  if (n < 0 || n >= static_cast<int>(set->demos.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("--demo=", n, ": the file has demos 0..", set->demos.size() - 1));
  }
  if (set->state_dim == 0) {
    return absl::FailedPreconditionError(absl::StrCat(
        "'", path, "' has no states (collected before they were recorded); collect it again"));
  }
  absl::StatusOr<std::unique_ptr<actor::Task>> task = TaskOfFile(path, *set);
  if (!task.ok()) return task.status();
  const mjModel* m = (*task)->model();
  if (actor::SimStateSize(m) != set->state_dim) {
    return absl::FailedPreconditionError(
        absl::StrCat("'", path, "' records states of ", set->state_dim, " values, but task ",
                     (*task)->spec().name, " has ", actor::SimStateSize(m),
                     " (the task's model changed since the demos were collected)"));
  }
  int width = 0, height = 0;
  if (std::sscanf(absl::GetFlag(FLAGS_video_size).c_str(), "%dx%d", &width, &height) != 2 ||
      width < 16 || height < 16 || width > 4096 || height > 4096) {
    return absl::InvalidArgumentError("--video_size must be WIDTHxHEIGHT, e.g. 480x360");
  }
  absl::StatusOr<std::unique_ptr<actor::OffscreenRenderer>> renderer =
      actor::OffscreenRenderer::Create(m, width, height);
  if (!renderer.ok()) return renderer.status();
  const double dt = (*task)->spec().control_dt;
  const int fps = dt > 0 ? std::max(1, std::min(60, static_cast<int>(std::lround(1.0 / dt)))) : 25;
  absl::StatusOr<std::unique_ptr<Mp4Writer>> mp4 = Mp4Writer::Open(video, width, height, fps);
  if (!mp4.ok()) return mp4.status();
  actor::MjDataPtr d(mj_makeData(m));
  const Demo& demo = set->demos[n];
  std::vector<uint8_t> frame;
  std::vector<std::vector<uint8_t>> kept;
  float reward = 0;
  for (int t = 0; t < demo.length; ++t) {
    actor::SetSimState(m, d.get(), &demo.states[static_cast<size_t>(t) * set->state_dim]);
    reward += demo.rewards[t];
    actor::Overlay overlay;
    overlay.left = "demo\nstep\nreward";
    overlay.right = absl::StrFormat("%d\n%d / %d\n%g", n, t, demo.length, reward);
    overlay.bar_fraction = static_cast<float>(t + 1) / demo.length;
    overlay.bar_rgb = {0.3f, 0.6f, 0.9f};
    (*renderer)->Render(d.get(), &overlay, &frame);
    absl::Status s = (*mp4)->Write(frame);
    if (!s.ok()) return s;
    if (t % 4 == 0) kept.push_back(frame);
  }
  absl::Status s = (*mp4)->Close();
  if (!s.ok()) return s;
  const std::string sheet =
      (absl::EndsWith(video, ".mp4") ? video.substr(0, video.size() - 4) : video) + "_sheet.png";
  s = WriteContactSheet(sheet, width, height, kept);
  if (!s.ok()) return s;
  std::printf("wrote %s (%d frames at %d fps) and %s: demo_%d, %s\n", video.c_str(), demo.length,
              fps, sheet.c_str(), n, demo.success ? "successful" : "unsuccessful");
  return absl::OkStatus();
}

}  // namespace

const Command kReplayCommand = {
    "replay",
    "validate a demonstration file, summarise it, and film a demo from its states",
    R"(dehp replay: read and validate a demonstration file (checksums, shapes, ranges),
print its layout (observation keys, states, next_obs) and, with --video, film one demo
from its recorded MuJoCo states: each frame is the state as collected, not re-simulated.

usage: dehp replay DEMOS.h5 [--demo=N --video=OUT.mp4 [--video_size=WxH]]

  --demo=N           the demo to film, data/demo_N (default 0)
  --video=OUT.mp4    write the film (ffmpeg, headless EGL rendering), and OUT_sheet.png,
                     a contact sheet of 12 frames
  --video_size=WxH   frame size (default 480x360)

The task is rebuilt from the file's task_config attribute (dehp collect records it), and
the film plays at the task's control rate.
)",
    Run,
};

}  // namespace dehp::cli
