#include "learner/service/server_security.h"

#include <sys/stat.h>

#include <cstdio>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "common/file_io.h"
#include "common/log.h"
#include "grpcpp/security/auth_context.h"
#include "grpcpp/security/server_credentials.h"

namespace dehp::service {
namespace {

absl::StatusOr<std::string> ReadPem(const std::string& path, const char* what) {
  absl::StatusOr<std::string> s = ReadFile(path);
  if (!s.ok())
    return absl::Status(s.status().code(), absl::StrCat(what, ": ", s.status().message()));
  if (!absl::StrContains(*s, "-----BEGIN")) {
    return absl::InvalidArgumentError(absl::StrCat(what, " '", path, "' is not a PEM file"));
  }
  return s;
}

}  // namespace

bool IsLoopbackHost(const std::string& host) {
  return host == "localhost" || host == "::1" || host == "[::1]" || absl::StartsWith(host, "127.");
}

bool IsLoopbackPeer(const std::string& peer) {
  return absl::StartsWith(peer, "ipv4:127.") || absl::StartsWith(peer, "ipv6:[::1]") ||
         absl::StartsWith(peer, "ipv6:[::ffff:127.") || absl::StartsWith(peer, "unix:");
}

absl::StatusOr<std::string> ReadTokenFile(const std::string& path) {
  absl::StatusOr<std::string> s = ReadFile(path);
  if (!s.ok())
    return absl::Status(s.status().code(), absl::StrCat("token file: ", s.status().message()));
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
    // As ssh does for a private key: say so, but go on.
    Log(LogLevel::kWarning,
        "warning: token file '%s' is readable by group or others (mode %04o); "
        "chmod 600 it\n",
        path.c_str(), static_cast<unsigned>(st.st_mode & 07777));
  }
  const std::string token(absl::StripAsciiWhitespace(*s));
  if (token.empty())
    return absl::InvalidArgumentError(absl::StrCat("token file '", path, "' is empty"));
  return token;
}

absl::StatusOr<ServerSecurity> MakeServerSecurity(const ServerSecurityOptions& o,
                                                  const std::string& host) {
  ServerSecurity out;
  out.status_open = o.status_open;
  const bool tls = !o.tls_cert_file.empty() || !o.tls_key_file.empty();
  if (tls && (o.tls_cert_file.empty() || o.tls_key_file.empty())) {
    return absl::InvalidArgumentError("TLS needs both --tls_cert and --tls_key");
  }
  if (!tls && !o.tls_client_ca_file.empty()) {
    return absl::InvalidArgumentError("--tls_client_ca needs --tls_cert and --tls_key");
  }
  if (!o.token_file.empty()) {
    absl::StatusOr<std::string> t = ReadTokenFile(o.token_file);
    if (!t.ok()) return t.status();
    out.token = *t;
  }
  if (tls) {
    grpc::SslServerCredentialsOptions ssl;
    absl::StatusOr<std::string> cert = ReadPem(o.tls_cert_file, "--tls_cert");
    if (!cert.ok()) return cert.status();
    absl::StatusOr<std::string> key = ReadPem(o.tls_key_file, "--tls_key");
    if (!key.ok()) return key.status();
    ssl.pem_key_cert_pairs.push_back({*key, *cert});
    if (!o.tls_client_ca_file.empty()) {
      absl::StatusOr<std::string> ca = ReadPem(o.tls_client_ca_file, "--tls_client_ca");
      if (!ca.ok()) return ca.status();
      ssl.pem_root_certs = *ca;
      ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    out.credentials = grpc::SslServerCredentials(ssl);
    out.description = o.tls_client_ca_file.empty() ? "TLS" : "mTLS";
  } else {
    out.credentials = grpc::InsecureServerCredentials();
    out.description = "plaintext";
  }
  if (!out.token.empty()) absl::StrAppend(&out.description, " + token");
  out.client_auth = !out.token.empty() || (tls && !o.tls_client_ca_file.empty());
  if (!out.client_auth && !o.insecure && !IsLoopbackHost(host)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "refusing to listen on '", host, "' without client authentication",
        tls ? " (--tls_cert/--tls_key alone authenticate the server, not its clients: anyone "
              "who trusts the CA could call Shutdown)"
            : "",
        ": give --token_file and/or --tls_client_ca (mTLS) (deploy/README.md, Security), use "
        "--host=127.0.0.1, or pass --insecure"));
  }
  return out;
}

std::string PeerIdentity(const grpc::CallbackServerContext& ctx) {
  const std::shared_ptr<const grpc::AuthContext> auth = ctx.auth_context();
  if (auth == nullptr || !auth->IsPeerAuthenticated()) return "";
  std::string out;
  for (const grpc::string_ref& name : auth->GetPeerIdentity()) {
    if (!out.empty()) out += ',';
    out.append(name.data(), name.size());
  }
  return out;
}

absl::Status CheckToken(const grpc::CallbackServerContext& ctx, const std::string& token) {
  if (token.empty()) return absl::OkStatus();
  const auto& md = ctx.client_metadata();
  auto it = md.find("authorization");
  if (it == md.end()) {
    return absl::UnauthenticatedError("missing 'authorization: Bearer <token>' metadata");
  }
  const std::string want = absl::StrCat("Bearer ", token);
  const grpc::string_ref got = it->second;
  // Compare every byte whatever the first mismatch, so timing says nothing
  // about how much of a guess was right.
  unsigned char diff = got.size() == want.size() ? 0 : 1;
  for (size_t i = 0; i < want.size(); ++i) {
    diff |= static_cast<unsigned char>(want[i] ^ (i < got.size() ? got.data()[i] : 0));
  }
  if (diff != 0) return absl::UnauthenticatedError("wrong bearer token");
  return absl::OkStatus();
}

}  // namespace dehp::service
