#include "learner/service/listener_watchdog.h"

#include <sys/resource.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace dehp::service {
namespace {

// Adds the accept queues of LISTEN sockets on `port` in one /proc/net/tcp*
// table; false if the file cannot be read.
bool AddQueues(const std::string& path, int port, int* queued, bool* found) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    // sl local_address rem_address st tx_queue:rx_queue ...
    std::istringstream in(line);
    std::string sl, local, remote, state, queues;
    if (!(in >> sl >> local >> remote >> state >> queues)) continue;
    if (state != "0A") continue;  // TCP_LISTEN
    const size_t colon = local.rfind(':');
    uint32_t p = 0;
    if (colon == std::string::npos || !absl::SimpleHexAtoi(local.substr(colon + 1), &p)) continue;
    if (static_cast<int>(p) != port) continue;
    const size_t q = queues.find(':');
    uint32_t rx = 0;
    if (q == std::string::npos || !absl::SimpleHexAtoi(queues.substr(q + 1), &rx)) continue;
    *found = true;
    *queued += static_cast<int>(rx);  // for a listening socket: its accept queue
  }
  return true;
}

}  // namespace

std::optional<int> AcceptQueueLength(int port, const std::string& tcp_file,
                                     const std::string& tcp6_file) {
  int queued = 0;
  bool found = false;
  const bool v4 = AddQueues(tcp_file, port, &queued, &found);
  const bool v6 = AddQueues(tcp6_file, port, &queued, &found);
  if ((!v4 && !v6) || !found) return std::nullopt;
  return queued;
}

std::string RaiseOpenFileLimit() {
  rlimit r{};
  if (getrlimit(RLIMIT_NOFILE, &r) != 0 || r.rlim_cur >= r.rlim_max) return "";
  const rlim_t old = r.rlim_cur;
  r.rlim_cur = r.rlim_max;
  if (setrlimit(RLIMIT_NOFILE, &r) != 0) return "";
  return absl::StrCat(old, " -> ", r.rlim_cur);
}

int OpenFileCount() {
  std::error_code ec;
  int n = 0;
  for (auto it = std::filesystem::directory_iterator("/proc/self/fd", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    ++n;
  }
  return ec ? -1 : n;
}

long OpenFileLimit() {
  rlimit r{};
  if (getrlimit(RLIMIT_NOFILE, &r) != 0) return -1;
  return static_cast<long>(r.rlim_cur);
}

}  // namespace dehp::service
