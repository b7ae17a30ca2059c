// When `dehp train` restarts a crashed child process, and when it gives up.
//
// A child may crash at most `max_restarts` times within any `window`; the
// next crash inside the window ends the run. Crashes older than the window
// are forgotten, so a long run survives occasional crashes however many it
// sees in its lifetime. Each restart waits a backoff that doubles with every
// crash still inside the window (initial, 2x, 4x, ... up to max_backoff), so
// a child that dies at start-up does not spin.
#ifndef DEHP_TOOLS_DEHP_RESTART_POLICY_H_
#define DEHP_TOOLS_DEHP_RESTART_POLICY_H_

#include <algorithm>
#include <deque>

#include "absl/time/time.h"

namespace dehp::cli {

class RestartPolicy {
 public:
  RestartPolicy(int max_restarts, absl::Duration window, absl::Duration initial_backoff,
                absl::Duration max_backoff)
      : max_restarts_(max_restarts),
        window_(window),
        initial_backoff_(initial_backoff),
        max_backoff_(max_backoff) {}

  struct Decision {
    bool give_up = false;
    absl::Duration delay;  // wait this long before the restart
    int recent = 0;        // crashes inside the window, this one included
  };

  // Records a crash at `now` and says what to do.
  Decision OnCrash(absl::Time now) {
    while (!crashes_.empty() && now - crashes_.front() > window_) crashes_.pop_front();
    crashes_.push_back(now);
    ++total_;
    Decision d;
    d.recent = static_cast<int>(crashes_.size());
    d.give_up = d.recent > max_restarts_;
    d.delay = initial_backoff_;
    for (int k = 1; k < d.recent && d.delay < max_backoff_; ++k) d.delay *= 2;
    d.delay = std::min(d.delay, max_backoff_);
    return d;
  }

  int total() const { return total_; }
  absl::Duration window() const { return window_; }

 private:
  int max_restarts_;
  absl::Duration window_;
  absl::Duration initial_backoff_;
  absl::Duration max_backoff_;
  std::deque<absl::Time> crashes_;
  int total_ = 0;
};

}  // namespace dehp::cli

#endif  // DEHP_TOOLS_DEHP_RESTART_POLICY_H_
