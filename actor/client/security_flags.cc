#include "actor/client/security_flags.h"

#include <string>

#include "absl/flags/flag.h"

ABSL_FLAG(std::string, tls_ca, "", "PEM CA of the learner's certificate (enables TLS)");
ABSL_FLAG(std::string, tls_cert, "", "PEM client certificate, when the learner requires one");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of --tls_cert");
ABSL_FLAG(std::string, tls_server_name, "",
          "name to expect in the learner's certificate (default: the host of --learner)");
ABSL_FLAG(std::string, token_file, "", "file holding the learner's shared bearer token");

namespace dehp::actor {

ClientSecurityOptions ClientSecurityFromFlags() {
  ClientSecurityOptions o;
  o.tls_ca_file = absl::GetFlag(FLAGS_tls_ca);
  o.tls_cert_file = absl::GetFlag(FLAGS_tls_cert);
  o.tls_key_file = absl::GetFlag(FLAGS_tls_key);
  o.tls_server_name = absl::GetFlag(FLAGS_tls_server_name);
  o.token_file = absl::GetFlag(FLAGS_token_file);
  return o;
}

}  // namespace dehp::actor
