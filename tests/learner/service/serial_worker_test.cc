#include "learner/service/serial_worker.h"

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"

namespace dehp::service {
namespace {

TEST(SerialWorkerTest, RunsJobsOneAtATimeInPostOrder) {
  std::vector<int> order;  // touched only by the worker thread until Drain
  std::atomic<int> running{0}, most{0};
  SerialWorker w("test", 100);
  for (int i = 0; i < 50; ++i) {
    w.Post([&, i] {
      most = std::max(most.load(), ++running);
      order.push_back(i);
      --running;
    });
  }
  w.Drain();
  ASSERT_EQ(order.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(order[i], i);
  EXPECT_EQ(most.load(), 1);
  EXPECT_EQ(w.pending(), 0u);
}

TEST(SerialWorkerTest, PostBlocksWhileMaxPendingJobsWait) {
  absl::Notification release;
  SerialWorker w("test", 2);
  w.Post([&] { release.WaitForNotification(); });  // running
  w.Post([] {});                                   // waiting: 1
  w.Post([] {});                                   // waiting: 2 = max
  EXPECT_EQ(w.pending(), 3u);
  std::atomic<bool> posted{false};
  std::thread poster([&] {
    w.Post([] {});
    posted = true;
  });
  // Posting a fourth job cannot finish until the first one is released.
  absl::SleepFor(absl::Milliseconds(100));
  EXPECT_FALSE(posted.load());
  release.Notify();
  poster.join();
  EXPECT_TRUE(posted.load());
  w.Drain();
  EXPECT_EQ(w.pending(), 0u);
}

TEST(SerialWorkerTest, DestructorRunsWhatWasPosted) {
  std::atomic<int> ran{0};
  {
    SerialWorker w("test", 8);
    for (int i = 0; i < 8; ++i) w.Post([&] { ++ran; });
  }
  EXPECT_EQ(ran.load(), 8);
}

}  // namespace
}  // namespace dehp::service
