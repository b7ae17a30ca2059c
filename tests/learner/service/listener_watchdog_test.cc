#include "learner/service/listener_watchdog.h"

#include <filesystem>
#include <fstream>

#include "gtest/gtest.h"

namespace dehp::service {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::path(::testing::TempDir()) / name).string();
  std::ofstream(path) << text;
  return path;
}

constexpr char kHeader[] =
    "  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout "
    "inode\n";

TEST(ListenerWatchdogTest, SumsTheAcceptQueuesOfListeningSocketsOnThePort) {
  // 0x1F90 = 8080: listening on 127.0.0.1 with 3 queued, an established
  // connection to it (ignored), and another port's listener.
  const std::string v4 = Write(
      "tcp", std::string(kHeader) +
                 "   0: 0100007F:1F90 00000000:0000 0A 00000000:00000003 00:00000000 00000000  0 0 "
                 "1 1\n"
                 "   1: 0100007F:1F90 0100007F:D431 01 00000000:00000009 00:00000000 00000000  0 0 "
                 "2 1\n"
                 "   2: 00000000:0016 00000000:0000 0A 00000000:00000007 00:00000000 00000000  0 0 "
                 "3 1\n");
  const std::string v6 =
      Write("tcp6",
            std::string(kHeader) +
                "   0: 00000000000000000000000000000000:1F90 00000000000000000000000000000000:0000 "
                "0A 00000000:00000002 00:00000000 00000000  0 0 4 1\n");
  EXPECT_EQ(AcceptQueueLength(8080, v4, v6), 5);
  EXPECT_EQ(AcceptQueueLength(22, v4, v6), 7);
  EXPECT_FALSE(AcceptQueueLength(9999, v4, v6).has_value());  // no listener there
  EXPECT_FALSE(AcceptQueueLength(8080, "/nonexistent", "/nonexistent").has_value());
}

TEST(ListenerWatchdogTest, ThisProcessHasOpenFilesWithinItsLimit) {
  const int n = OpenFileCount();
  EXPECT_GT(n, 2);
  EXPECT_LE(n, OpenFileLimit());
}

}  // namespace
}  // namespace dehp::service
