#include "learner/service/server_security.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "gtest/gtest.h"

namespace dehp::service {
namespace {

std::string TempFile(const std::string& name, const std::string& contents) {
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path) << contents;
  return path;
}

TEST(ServerSecurityTest, LoopbackHosts) {
  EXPECT_TRUE(IsLoopbackHost("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackHost("127.1.2.3"));
  EXPECT_TRUE(IsLoopbackHost("localhost"));
  EXPECT_TRUE(IsLoopbackHost("::1"));
  EXPECT_TRUE(IsLoopbackHost("[::1]"));
  EXPECT_FALSE(IsLoopbackHost("0.0.0.0"));
  EXPECT_FALSE(IsLoopbackHost("10.0.0.5"));
  EXPECT_FALSE(IsLoopbackHost("[::]"));
  EXPECT_FALSE(IsLoopbackHost("learner.example.org"));
}

TEST(ServerSecurityTest, PublicAddressNeedsCredentialsOrInsecure) {
  ServerSecurityOptions o;
  absl::StatusOr<ServerSecurity> s = MakeServerSecurity(o, "0.0.0.0");
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(s.status()));
  EXPECT_NE(s.status().message().find("--token_file"), std::string::npos);
  EXPECT_TRUE(MakeServerSecurity(o, "127.0.0.1").ok());
  o.insecure = true;
  EXPECT_TRUE(MakeServerSecurity(o, "0.0.0.0").ok());
  o.insecure = false;
  o.token_file = TempFile("dehp_security_test_token", "  s3cret\n");
  s = MakeServerSecurity(o, "0.0.0.0");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->token, "s3cret");
  EXPECT_EQ(s->description, "plaintext + token");
}

TEST(ServerSecurityTest, ServerOnlyTlsIsNotClientAuthentication) {
  ServerSecurityOptions o;
  o.tls_cert_file = TempFile("dehp_security_test_cert_pem", "-----BEGIN CERTIFICATE-----\n");
  o.tls_key_file = TempFile("dehp_security_test_key_pem", "-----BEGIN PRIVATE KEY-----\n");
  absl::StatusOr<ServerSecurity> s = MakeServerSecurity(o, "0.0.0.0");
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(s.status()));
  EXPECT_NE(s.status().message().find("not its clients"), std::string::npos) << s.status();
  s = MakeServerSecurity(o, "127.0.0.1");  // loopback: fine, but no client authentication
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_FALSE(s->client_auth);
  o.tls_client_ca_file = TempFile("dehp_security_test_ca_pem", "-----BEGIN CERTIFICATE-----\n");
  s = MakeServerSecurity(o, "0.0.0.0");  // mTLS
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->client_auth);
  o.tls_client_ca_file.clear();
  o.token_file = TempFile("dehp_security_test_token2", "abc\n");
  s = MakeServerSecurity(o, "0.0.0.0");  // TLS + token
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->client_auth);
}

TEST(ServerSecurityTest, LoopbackPeers) {
  EXPECT_TRUE(IsLoopbackPeer("ipv4:127.0.0.1:50051"));
  EXPECT_TRUE(IsLoopbackPeer("ipv6:[::1]:41000"));
  EXPECT_TRUE(IsLoopbackPeer("ipv6:[::ffff:127.0.0.1]:41000"));
  EXPECT_TRUE(IsLoopbackPeer("unix:/tmp/sock"));
  EXPECT_FALSE(IsLoopbackPeer("ipv4:10.0.0.2:50051"));
  EXPECT_FALSE(IsLoopbackPeer("ipv6:[fd00::2]:50051"));
  EXPECT_FALSE(IsLoopbackPeer("ipv4:128.0.0.1:1"));
}

TEST(ServerSecurityTest, BadCredentialFilesAreClearErrors) {
  ServerSecurityOptions o;
  o.token_file = TempFile("dehp_security_test_empty", " \n");
  EXPECT_TRUE(absl::IsInvalidArgument(MakeServerSecurity(o, "127.0.0.1").status()));
  o.token_file = "/nonexistent/token";
  EXPECT_FALSE(MakeServerSecurity(o, "127.0.0.1").ok());
  o = ServerSecurityOptions();
  o.tls_cert_file = TempFile("dehp_security_test_cert", "not a certificate");
  EXPECT_TRUE(absl::IsInvalidArgument(MakeServerSecurity(o, "127.0.0.1").status()));  // no key
  o.tls_key_file = TempFile("dehp_security_test_key", "not a key");
  absl::StatusOr<ServerSecurity> s = MakeServerSecurity(o, "127.0.0.1");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("not a PEM file"), std::string::npos);
  o = ServerSecurityOptions();
  o.tls_client_ca_file = TempFile("dehp_security_test_ca", "-----BEGIN CERTIFICATE-----");
  EXPECT_TRUE(absl::IsInvalidArgument(MakeServerSecurity(o, "127.0.0.1").status()));
}

}  // namespace
}  // namespace dehp::service
