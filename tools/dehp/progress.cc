#include "tools/dehp/progress.h"

#include <unistd.h>

#include <cstdio>

#include "absl/strings/str_format.h"

namespace dehp::cli {

Progress::Progress(std::string label, int64_t total)
    : label_(std::move(label)),
      total_(total > 0 ? total : 1),
      start_(absl::Now()),
      last_draw_(absl::InfinitePast()),
      tty_(::isatty(::fileno(stderr)) != 0) {}

void Progress::Update(int64_t done, const std::string& text) {
  const absl::Time now = absl::Now();
  const int64_t decile = done * 10 / total_;
  if (tty_ ? now - last_draw_ < absl::Milliseconds(200) : decile == last_decile_) return;
  last_draw_ = now;
  last_decile_ = decile;
  const double secs = absl::ToDoubleSeconds(now - start_);
  const double rate = secs > 0 ? done / secs : 0.0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0.0;
  const int width = 24;
  const int filled = static_cast<int>(width * done / total_);
  std::string bar(filled, '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "%s%s [%s] %lld/%lld %.0f/s eta %.0fs %s%s", tty_ ? "\r" : "",
               label_.c_str(), bar.c_str(), static_cast<long long>(done),
               static_cast<long long>(total_), rate, eta, text.c_str(), tty_ ? "\033[K" : "\n");
  std::fflush(stderr);
}

void Progress::Finish(const std::string& text) {
  const double secs = absl::ToDoubleSeconds(absl::Now() - start_);
  std::fprintf(stderr, "%s%s done: %lld in %.1fs %s%s\n", tty_ ? "\r" : "", label_.c_str(),
               static_cast<long long>(total_), secs, text.c_str(), tty_ ? "\033[K" : "");
}

}  // namespace dehp::cli
