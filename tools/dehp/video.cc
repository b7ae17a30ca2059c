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

absl::StatusOr<std::unique_ptr<Mp4Writer>> Mp4Writer::Open(const std::string& path, int width,
                                                           int height, int fps) {
  if (std::system("command -v ffmpeg > /dev/null 2>&1") != 0) {
    return absl::FailedPreconditionError(
        "writing video needs ffmpeg on the PATH (Debian: apt-get install ffmpeg; tools/setup.sh "
        "does)");
  }
  const std::string cmd = absl::StrFormat(
      "ffmpeg -y -loglevel error -f rawvideo -pix_fmt rgb24 -s %dx%d -r %d -i - "
      "-pix_fmt yuv420p -vcodec libx264 %s",
      width, height, fps, Quote(path));
  std::unique_ptr<Mp4Writer> w(new Mp4Writer());
  w->path_ = path;
  w->frame_bytes_ = static_cast<size_t>(width) * height * 3;
  w->pipe_ = ::popen(cmd.c_str(), "w");
  if (w->pipe_ == nullptr) return absl::InternalError(absl::StrCat("cannot start: ", cmd));
  return w;
}

Mp4Writer::~Mp4Writer() {
  if (pipe_ != nullptr) {
    ::pclose(pipe_);
    std::remove(path_.c_str());
  }
}

absl::Status Mp4Writer::Write(const std::vector<uint8_t>& rgb) {
  if (rgb.size() != frame_bytes_) return absl::InternalError("Mp4Writer: wrong frame size");
  ok_ = ok_ && std::fwrite(rgb.data(), 1, rgb.size(), pipe_) == rgb.size();
  return ok_ ? absl::OkStatus() : absl::InternalError("ffmpeg stopped reading " + path_);
}

absl::Status Mp4Writer::Close() {
  const int rc = ::pclose(pipe_);
  pipe_ = nullptr;
  if (rc != 0 || !ok_) return absl::InternalError(absl::StrCat("ffmpeg failed to write ", path_));
  return absl::OkStatus();
}

absl::Status WritePng(const std::string& path, int width, int height,
                      const std::vector<uint8_t>& rgb) {
  const std::string cmd = absl::StrFormat(
      "ffmpeg -y -loglevel error -f rawvideo -pix_fmt rgb24 -s %dx%d -i - -frames:v 1 %s", width,
      height, Quote(path));
  FILE* pipe = ::popen(cmd.c_str(), "w");
  if (pipe == nullptr) return absl::InternalError(absl::StrCat("cannot start: ", cmd));
  const bool ok = std::fwrite(rgb.data(), 1, rgb.size(), pipe) == rgb.size();
  if (::pclose(pipe) != 0 || !ok) return absl::InternalError("ffmpeg failed to write " + path);
  return absl::OkStatus();
}

absl::Status WriteContactSheet(const std::string& path, int width, int height,
                               const std::vector<std::vector<uint8_t>>& frames) {
  if (frames.empty()) return absl::InvalidArgumentError("no frames for a contact sheet");
  const int cols = 4, rows = 3, w = width / 2, h = height / 2;
  std::vector<uint8_t> sheet(static_cast<size_t>(cols) * w * rows * h * 3, 255);
  for (int k = 0; k < cols * rows; ++k) {
    const std::vector<uint8_t>& f = frames[k * (frames.size() - 1) / (cols * rows - 1)];
    const int x0 = (k % cols) * w, y0 = (k / cols) * h;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        for (int c = 0; c < 3; ++c) {
          sheet[((static_cast<size_t>(y0 + y) * cols * w) + x0 + x) * 3 + c] =
              f[((static_cast<size_t>(2 * y) * width) + 2 * x) * 3 + c];
        }
      }
    }
  }
  return WritePng(path, cols * w, rows * h, sheet);
}

absl::Status WriteVideos(const actor::Task& task, const diffusion::DiffusionPolicy& policy,
                         const std::function<std::unique_ptr<actor::HorizonPolicy>()>& make_horizon,
                         const VideoOptions& o, std::vector<std::string>* written) {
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
    absl::StatusOr<std::unique_ptr<Mp4Writer>> video =
        Mp4Writer::Open(mp4, o.width, o.height, o.fps);
    if (!video.ok()) return video.status();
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
      absl::Status s = (*video)->Write(frame);
      if (!s.ok()) return s;
      if (e == 0 && step % 8 == 0) kept.push_back(frame);
    }
    absl::Status s = (*video)->Close();
    if (!s.ok()) return s;
    written->push_back(mp4);
  }
  if (!kept.empty()) {
    const std::string png = o.stem + "_sheet.png";
    absl::Status s = WriteContactSheet(png, o.width, o.height, kept);
    if (!s.ok()) return s;
    written->push_back(png);
  }
  return absl::OkStatus();
}

}  // namespace dehp::cli
