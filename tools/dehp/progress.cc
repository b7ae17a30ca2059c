#include "tools/dehp/progress.h"

#include <unistd.h>

#include <algorithm>
#include <utility>

#include "absl/strings/str_format.h"

namespace dehp::cli {

Progress::Progress(std::string label, int64_t total) : Progress(std::move(label), total, Sink{}) {}

Progress::Progress(std::string label, int64_t total, Sink sink)
    : label_(std::move(label)),
      total_(total > 0 ? total : 1),
      out_(sink.out != nullptr ? sink.out : stderr),
      tty_(sink.tty >= 0 ? sink.tty != 0 : ::isatty(::fileno(out_)) != 0),
      now_(std::move(sink.now)),
      log_every_(sink.log_every),
      start_(Now()),
      last_draw_(absl::InfinitePast()) {}

void Progress::ResumeAt(int64_t done) {
  resumed_ = std::clamp<int64_t>(done, 0, total_);
  start_ = Now();
}

void Progress::Update(int64_t done, const std::string& text) {
  const absl::Time now = Now();
  const int64_t decile = done * 10 / total_;
  const bool draw = tty_ ? now - last_draw_ >= absl::Milliseconds(200)
                         : decile != last_decile_ || now - last_draw_ >= log_every_;
  if (!draw) return;
  last_draw_ = now;
  last_decile_ = decile;
  const double secs = absl::ToDoubleSeconds(now - start_);
  const double rate = secs > 0 ? (done - resumed_) / secs : 0.0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0.0;
  const int width = 24;
  const int filled = static_cast<int>(width * done / total_);
  std::string bar(filled, '#');
  bar.resize(width, '.');
  std::fprintf(out_, "%s%s [%s] %lld/%lld %.0f/s eta %.0fs %s%s", tty_ ? "\r" : "", label_.c_str(),
               bar.c_str(), static_cast<long long>(done), static_cast<long long>(total_), rate, eta,
               text.c_str(), tty_ ? "\033[K" : "\n");
  std::fflush(out_);
}

void Progress::Finish(const std::string& text) {
  const double secs = absl::ToDoubleSeconds(Now() - start_);
  const std::string resumed =
      resumed_ > 0 ? absl::StrFormat(" (resumed at %lld)", static_cast<long long>(resumed_)) : "";
  std::fprintf(out_, "%s%s done: %lld in %.1fs%s %s%s\n", tty_ ? "\r" : "", label_.c_str(),
               static_cast<long long>(total_ - resumed_), secs, resumed.c_str(), text.c_str(),
               tty_ ? "\033[K" : "");
  std::fflush(out_);
}

std::optional<absl::Duration> RemainingTime::Sample(int64_t done, int64_t total, absl::Time now) {
  if (first_done_ < 0 || done < first_done_) {  // the first sample, or a count that went back
    first_done_ = done;
    first_time_ = now;
    return std::nullopt;
  }
  if (done == first_done_ || now <= first_time_) return std::nullopt;
  const double per_unit = absl::ToDoubleSeconds(now - first_time_) / (done - first_done_);
  return absl::Seconds(per_unit * static_cast<double>(std::max<int64_t>(total - done, 0)));
}

std::string ShortDuration(absl::Duration d) {
  const int64_t s = std::max<int64_t>(absl::ToInt64Seconds(d + absl::Milliseconds(500)), 0);
  if (s >= 3600) return absl::StrFormat("%dh%02dm", s / 3600, s / 60 % 60);
  if (s >= 60) return absl::StrFormat("%dm%02ds", s / 60, s % 60);
  return absl::StrFormat("%ds", s);
}

}  // namespace dehp::cli
