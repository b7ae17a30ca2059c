// Who may talk to the learner: optional TLS (with client certificates when
// a client CA is given, i.e. mTLS) and an optional shared bearer token that
// every call must carry as "authorization: Bearer <token>" (GetStatus too,
// unless status_open). Without either the learner listens on loopback only,
// unless `insecure` says otherwise; the health service stays open for
// probes.
#ifndef DEHP_LEARNER_SERVICE_SERVER_SECURITY_H_
#define DEHP_LEARNER_SERVICE_SERVER_SECURITY_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_context.h"

namespace dehp::service {

struct ServerSecurityOptions {
  std::string tls_cert_file;       // PEM server certificate chain
  std::string tls_key_file;        // PEM private key
  std::string tls_client_ca_file;  // PEM CA: clients must present a certificate it signed
  std::string token_file;          // the shared bearer token (file contents, trimmed)
  bool status_open = false;        // GetStatus without a token
  bool insecure = false;           // allow a non-loopback address without TLS or token
};

struct ServerSecurity {
  std::shared_ptr<grpc::ServerCredentials> credentials;
  std::string token;  // empty: no token required
  bool status_open = false;
  std::string description;  // e.g. "mTLS + token", for the start-up line
  // Clients prove who they are: a bearer token, or mTLS (a client certificate
  // signed by --tls_client_ca). Server-side TLS alone authenticates only the
  // server: anyone who trusts its CA can call every RPC.
  bool client_auth = false;
};

// Reads the files and checks the combination against the listen host: a
// non-loopback host needs client authentication (a token or mTLS) unless
// options.insecure.
absl::StatusOr<ServerSecurity> MakeServerSecurity(const ServerSecurityOptions& options,
                                                  const std::string& host);

// True for 127.0.0.0/8, ::1 and "localhost".
bool IsLoopbackHost(const std::string& host);

// True when a gRPC peer string ("ipv4:127.0.0.1:5123", "ipv6:[::1]:5123",
// "unix:...") is on this machine.
bool IsLoopbackPeer(const std::string& peer);

// UNAUTHENTICATED unless the call carries the token (always OK when the
// token is empty). Constant-time in the token's contents.
absl::Status CheckToken(const grpc::CallbackServerContext& ctx, const std::string& token);

// The authenticated client identity of the call: the names of its verified
// client certificate (mTLS), joined by ','; "" without one. A bearer token
// identifies no one (every holder shares it).
std::string PeerIdentity(const grpc::CallbackServerContext& ctx);

// Reads a token file: its contents with surrounding whitespace removed;
// INVALID_ARGUMENT if that is empty.
absl::StatusOr<std::string> ReadTokenFile(const std::string& path);

}  // namespace dehp::service

#endif  // DEHP_LEARNER_SERVICE_SERVER_SECURITY_H_
