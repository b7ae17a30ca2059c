// Notices when gRPC has stopped accepting connections on the learner's port.
//
// gRPC's POSIX listener does not recover once accept() has failed with EMFILE
// (grpc/grpc#20418): after the file-descriptor pressure is gone, the kernel
// still completes TCP handshakes into the listening socket's accept queue,
// but nothing accepts them, so no client can connect again. The watchdog
// reads that queue's length from /proc/net/tcp{,6}: a healthy server drains
// it within milliseconds, so connections that stay queued across several
// checks mean the listener is dead and the server must be rebuilt.
#ifndef DEHP_LEARNER_SERVICE_LISTENER_WATCHDOG_H_
#define DEHP_LEARNER_SERVICE_LISTENER_WATCHDOG_H_

#include <optional>
#include <string>

namespace dehp::service {

// Connections waiting to be accepted by the listening TCP sockets on `port`
// (all addresses, IPv4 and IPv6) of this network namespace; nullopt when
// there is no such socket or /proc cannot be read. `tcp_files` overrides the
// /proc/net/tcp and /proc/net/tcp6 paths (tests).
std::optional<int> AcceptQueueLength(int port, const std::string& tcp_file = "/proc/net/tcp",
                                     const std::string& tcp6_file = "/proc/net/tcp6");

// Raises RLIMIT_NOFILE's soft limit to its hard limit; returns "old -> new"
// for the log, or "" when nothing changed.
std::string RaiseOpenFileLimit();

// Descriptors this process has open (from /proc/self/fd), -1 if unknown.
int OpenFileCount();

// The soft RLIMIT_NOFILE.
long OpenFileLimit();

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_LISTENER_WATCHDOG_H_
