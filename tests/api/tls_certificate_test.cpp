// armcapd's self-made TLS identity (tls_certificate.h) on a real state folder: made once with
// a 0600 key, kept on later starts, a certificate made again for a key left alone, and every
// damaged file refused by name without being overwritten. The fingerprint is checked against
// OpenSSL's command line, a second implementation, when it is installed.
#include <armcap/daemon/api_server.h>
#include <armcap/daemon/tls_certificate.h>

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

using namespace armcap::daemon;
namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kNames = {"kiosk-test", "127.0.0.1", "::1", "localhost"};

class SelfSignedTls : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("armcap-tls-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string state() const { return dir_.string(); }
  std::string keyPath() const { return selfSignedKeyPath(state()); }
  std::string certificatePath() const { return selfSignedCertificatePath(state()); }

  static std::string read(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  static void write(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  }

  // ApiError's message, "" when none was thrown.
  std::string errorOfLoading() const {
    try {
      loadOrCreateSelfSignedTls(state(), kNames);
    } catch (const ApiError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

// `openssl x509 -fingerprint -sha256` of the file, as "SHA256:AB:..."; "" without openssl.
std::string opensslFingerprint(const std::string& certificate) {
  FILE* pipe = ::popen(("openssl x509 -noout -fingerprint -sha256 -in '" + certificate + "' 2>/dev/null").c_str(), "r");
  if (!pipe) return "";
  char line[256] = {};
  const bool got = std::fgets(line, sizeof line, pipe) != nullptr;
  ::pclose(pipe);
  std::string text = got ? line : "";
  const size_t equals = text.find('=');
  if (equals == std::string::npos) return "";
  text = text.substr(equals + 1);
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  return "SHA256:" + text;
}

TEST_F(SelfSignedTls, IsMadeOnceWithAPrivateKeyAndKeptOnLaterStarts) {
  const mode_t previousUmask = ::umask(0);  // the key's mode must not depend on the umask
  const TlsIdentity first = loadOrCreateSelfSignedTls(state(), kNames);
  ::umask(previousUmask);
  EXPECT_TRUE(first.created);
  EXPECT_EQ(first.keyPath, keyPath());
  EXPECT_EQ(first.certificatePath, certificatePath());
  struct stat info {};
  ASSERT_EQ(::stat(keyPath().c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  EXPECT_EQ(read(keyPath()), first.keyPem);
  EXPECT_EQ(read(certificatePath()), first.certificatePem);
  EXPECT_NE(first.keyPem.find("-----BEGIN PRIVATE KEY-----"), std::string::npos);
  EXPECT_NE(first.certificatePem.find("-----BEGIN CERTIFICATE-----"), std::string::npos);
  // "SHA256:" and 32 bytes as two hex digits each, colon-separated.
  ASSERT_EQ(first.fingerprint.size(), 7u + 32 * 3 - 1) << first.fingerprint;
  EXPECT_EQ(first.fingerprint.rfind("SHA256:", 0), 0u);
  EXPECT_EQ(certificateFingerprint(first.certificatePem, "test"), first.fingerprint);
  const std::string openssl = opensslFingerprint(certificatePath());
  if (!openssl.empty()) EXPECT_EQ(openssl, first.fingerprint);
  for (const auto& entry : fs::directory_iterator(dir_))  // no temporary file left behind
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << entry.path();

  const TlsIdentity again = loadOrCreateSelfSignedTls(state(), kNames);
  EXPECT_FALSE(again.created);
  EXPECT_EQ(again.fingerprint, first.fingerprint);
  EXPECT_EQ(again.keyPem, first.keyPem);
  EXPECT_EQ(again.certificatePem, first.certificatePem);
}

// A crash after the key was renamed into place, before the certificate was: the next start
// makes a certificate for that key and keeps the key.
TEST_F(SelfSignedTls, AKeyLeftAloneGetsItsCertificate) {
  const TlsIdentity first = loadOrCreateSelfSignedTls(state(), kNames);
  fs::remove(certificatePath());
  const TlsIdentity second = loadOrCreateSelfSignedTls(state(), kNames);
  EXPECT_TRUE(second.created);
  EXPECT_EQ(second.keyPem, first.keyPem);
  EXPECT_EQ(read(keyPath()), first.keyPem);
  EXPECT_NE(second.fingerprint, first.fingerprint);  // a new certificate (serial, time)
  EXPECT_EQ(loadOrCreateSelfSignedTls(state(), kNames).fingerprint, second.fingerprint);
}

// Without its key a certificate is no use: a new key, a new certificate.
TEST_F(SelfSignedTls, ACertificateWithoutItsKeyIsReplaced) {
  const TlsIdentity first = loadOrCreateSelfSignedTls(state(), kNames);
  fs::remove(keyPath());
  const TlsIdentity second = loadOrCreateSelfSignedTls(state(), kNames);
  EXPECT_TRUE(second.created);
  EXPECT_NE(second.keyPem, first.keyPem);
  EXPECT_NE(second.fingerprint, first.fingerprint);
}

TEST_F(SelfSignedTls, DamagedFilesAreRefusedByNameAndKept) {
  const TlsIdentity first = loadOrCreateSelfSignedTls(state(), kNames);

  write(keyPath(), first.keyPem.substr(0, first.keyPem.size() / 2));  // half a key
  std::string error = errorOfLoading();
  EXPECT_NE(error.find(keyPath() + ": not a PEM private key"), std::string::npos) << error;
  EXPECT_NE(error.find("remove"), std::string::npos) << error;
  EXPECT_EQ(read(keyPath()), first.keyPem.substr(0, first.keyPem.size() / 2));
  EXPECT_EQ(read(certificatePath()), first.certificatePem);

  write(keyPath(), first.keyPem);
  write(certificatePath(), "not a certificate\n");
  error = errorOfLoading();
  EXPECT_NE(error.find(certificatePath() + " (remove"), std::string::npos) << error;
  EXPECT_NE(error.find("not a PEM certificate"), std::string::npos) << error;
  EXPECT_EQ(read(certificatePath()), "not a certificate\n");

  // Another identity's certificate beside this key.
  const fs::path other = dir_ / "other";
  fs::create_directories(other);
  const TlsIdentity stranger = loadOrCreateSelfSignedTls(other.string(), kNames);
  write(certificatePath(), stranger.certificatePem);
  error = errorOfLoading();
  EXPECT_NE(error.find(certificatePath() + ": not the certificate of " + keyPath()), std::string::npos)
      << error;
  EXPECT_EQ(read(certificatePath()), stranger.certificatePem);

  write(certificatePath(), first.certificatePem);
  ASSERT_EQ(::chmod(keyPath().c_str(), 0644), 0);
  error = errorOfLoading();
  EXPECT_NE(error.find("open to other users (mode 0644)"), std::string::npos) << error;
  ASSERT_EQ(::chmod(keyPath().c_str(), 0600), 0);
  EXPECT_EQ(loadOrCreateSelfSignedTls(state(), kNames).fingerprint, first.fingerprint);
}

TEST(CertificateFingerprint, RefusesWhatIsNotACertificate) {
  for (const char* bad : {"", "hello", "-----BEGIN CERTIFICATE-----\nAAAA\n-----END CERTIFICATE-----\n"}) {
    try {
      certificateFingerprint(bad, "f.pem");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const ApiError& e) {
      EXPECT_STREQ(e.what(), "f.pem: not a PEM certificate");
    }
  }
}

}  // namespace
