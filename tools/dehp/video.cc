#include "tools/dehp/video.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/batched_envs.h"
#include "actor/render/offscreen_renderer.h"
#include "common/thread_pool.h"
#include "tools/dehp/task_flags.h"

namespace dehp::cli {
namespace {

// Records the h chosen for env 0 (the video's only env).
class RecordingHorizon : public actor::HorizonPolicy {
 public:
  explicit RecordingHorizon(std::unique_ptr<actor::HorizonPolicy> inner)
      : inner_(std::move(inner)) {}
  void Choose(const nn::MatrixF& obs_n, const nn::MatrixF& chunk_n, const std::vector<Rng*>& rngs,
              std::vector<int>* h, std::vector<double>* logp) override {
    inner_->Choose(obs_n, chunk_n, rngs, h, logp);
    if (!h->empty()) last_h = (*h)[0];
  }
  int64_t version() const override { return inner_->version(); }
  int last_h = 0;

 private:
  std::unique_ptr<actor::HorizonPolicy> inner_;
};

// h = 1 (short, replanning often) dark blue ... h = H yellow.
std::array<float, 3> HorizonColour(int h, int horizon) {
  const float t = horizon > 1 ? static_cast<float>(h - 1) / static_cast<float>(horizon - 1) : 1;
  return {0.27f + 0.72f * t, 0.0f + 0.9f * t, 0.33f - 0.2f * t};
}

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

absl::Status WriteVideos(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                         const std::function<std::unique_ptr<actor::HorizonPolicy>()>& make_horizon,
                         const VideoOptions& o, std::vector<std::string>* written) {
  if (std::system("command -v ffmpeg > /dev/null 2>&1") != 0) {
    return absl::FailedPreconditionError(
        "--video needs ffmpeg on the PATH (Debian: apt-get install ffmpeg; tools/setup.sh does)");
  }
  absl::StatusOr<std::unique_ptr<actor::OffscreenRenderer>> renderer =
      actor::OffscreenRenderer::Create(task.model(), o.width, o.height);
  if (!renderer.ok()) return renderer.status();
  const actor::TaskSpec& spec = task.spec();
  ThreadPool pool(1);
  const uint64_t seed = DomainSeed(o.seed, SeedDomain::kEval);
  actor::BatchedEnvs envs(&task, 1, seed, task.config().action_noise(), &pool);
  actor::Rollout rollout(&envs, &policy, &pool, seed, o.gamma);
  RecordingHorizon horizon(make_horizon());
  rollout.Reset();
  std::vector<uint8_t> frame;
  std::vector<std::vector<uint8_t>> kept;  // every 8th frame of episode 0, for the sheet
  std::vector<ChunkTransition> transitions;
  std::vector<actor::EpisodeSummary> episodes;
  for (int e = 0; e < o.episodes; ++e) {
    const std::string mp4 = absl::StrCat(o.stem, "_ep", e, ".mp4");
    const std::string cmd = absl::StrFormat(
        "ffmpeg -y -loglevel error -f rawvideo -pix_fmt rgb24 -s %dx%d -r %d -i - "
        "-pix_fmt yuv420p -vcodec libx264 %s",
        o.width, o.height, o.fps, Quote(mp4));
    FILE* pipe = ::popen(cmd.c_str(), "w");
    if (pipe == nullptr) return absl::InternalError(absl::StrCat("cannot start: ", cmd));
    bool ok = true;
    for (int step = 0; step < 100000; ++step) {
      episodes.clear();
      rollout.Step(&horizon, &transitions, &episodes);
      transitions.clear();
      if (!episodes.empty()) break;  // env 0 was reset; its last frame is already written
      actor::Overlay overlay;
      overlay.left = "step\nstages\nh";
      overlay.right =
          absl::StrFormat("%d\n%d / %d\n%d", envs.t(0), envs.env(0).task_env().StagesDone(),
                          spec.num_stages, horizon.last_h);
      overlay.bar_fraction = static_cast<float>(horizon.last_h) / spec.horizon;
      overlay.bar_rgb = HorizonColour(horizon.last_h, spec.horizon);
      (*renderer)->Render(envs.env(0).task_env().data(), &overlay, &frame);
      ok = ok && std::fwrite(frame.data(), 1, frame.size(), pipe) == frame.size();
      if (e == 0 && step % 8 == 0) kept.push_back(frame);
    }
    if (::pclose(pipe) != 0 || !ok) {
      return absl::InternalError(absl::StrCat("ffmpeg failed to write ", mp4));
    }
    written->push_back(mp4);
  }
  // The contact sheet: 12 frames of episode 0, evenly spaced, at half size.
  if (!kept.empty()) {
    const int cols = 4, rows = 3, w = o.width / 2, h = o.height / 2;
    std::vector<uint8_t> sheet(static_cast<size_t>(cols) * w * rows * h * 3, 255);
    for (int k = 0; k < cols * rows; ++k) {
      const std::vector<uint8_t>& f = kept[k * (kept.size() - 1) / (cols * rows - 1)];
      const int x0 = (k % cols) * w, y0 = (k / cols) * h;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          for (int c = 0; c < 3; ++c) {
            sheet[((static_cast<size_t>(y0 + y) * cols * w) + x0 + x) * 3 + c] =
                f[((static_cast<size_t>(2 * y) * o.width) + 2 * x) * 3 + c];
          }
        }
      }
    }
    const std::string png = o.stem + "_sheet.png";
    const std::string cmd = absl::StrFormat(
        "ffmpeg -y -loglevel error -f rawvideo -pix_fmt rgb24 -s %dx%d -i - -frames:v 1 %s",
        cols * w, rows * h, Quote(png));
    FILE* pipe = ::popen(cmd.c_str(), "w");
    if (pipe == nullptr) return absl::InternalError(absl::StrCat("cannot start: ", cmd));
    const bool ok = std::fwrite(sheet.data(), 1, sheet.size(), pipe) == sheet.size();
    if (::pclose(pipe) != 0 || !ok) return absl::InternalError("ffmpeg failed to write " + png);
    written->push_back(png);
  }
  return absl::OkStatus();
}

}  // namespace dehp::cli
