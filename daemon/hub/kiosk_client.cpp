// The hub's HTTP client (cpp-httplib, built by Debian with OpenSSL): the kiosk's certificate
// is checked against the pinned SHA-256 in OpenSSL's verify callback, during the handshake,
// before the token is sent. No CA and no host name are involved: kiosks make their own
// self-signed certificates, and the pin is the whole trust.
#include "kiosk_client.h"

#include <httplib.h>
#include <openssl/evp.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include <cstring>
#include <fstream>
#include <sstream>

namespace armcap::daemon {

namespace {

// Accepts the chain only when the server's own certificate (depth 0) has the pinned digest;
// the pin is the SSL_CTX's app data. Certificates above it are not judged: the handshake
// proves the server holds the pinned certificate's key.
int verifyPinned(int /*preverified*/, X509_STORE_CTX* store) {
  if (X509_STORE_CTX_get_error_depth(store) != 0) return 1;
  auto* ssl = static_cast<SSL*>(
      X509_STORE_CTX_get_ex_data(store, SSL_get_ex_data_X509_STORE_CTX_idx()));
  const auto* pin =
      ssl ? static_cast<const std::array<unsigned char, 32>*>(SSL_CTX_get_app_data(SSL_get_SSL_CTX(ssl)))
          : nullptr;
  X509* certificate = X509_STORE_CTX_get_current_cert(store);
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (!pin || !certificate || X509_digest(certificate, EVP_sha256(), digest, &length) != 1 ||
      length != pin->size() || std::memcmp(digest, pin->data(), length) != 0) {
    X509_STORE_CTX_set_error(store, X509_V_ERR_CERT_REJECTED);
    return 0;
  }
  return 1;
}

std::string readToken(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot read the kiosk's API token");
  std::stringstream text;
  text << in.rdbuf();
  std::string token = text.str();
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r' || token.back() == ' '))
    token.pop_back();
  if (token.empty()) throw ConfigError(path + ": the kiosk's API token file is empty");
  return token;
}

}  // namespace

struct KioskClient::Impl {
  HubKiosk kiosk;
  httplib::Client client;
  Impl(const HubKiosk& k, const std::string& token, double timeout_s) : kiosk(k), client(k.url) {
    const auto seconds = static_cast<time_t>(timeout_s);
    const auto micros = static_cast<time_t>((timeout_s - static_cast<double>(seconds)) * 1e6);
    client.set_connection_timeout(seconds, micros);
    client.set_read_timeout(seconds, micros);
    client.set_write_timeout(seconds, micros);
    client.set_tcp_nodelay(true);  // 26 ms per keep-alive request without it
    client.set_keep_alive(true);
    client.set_bearer_token_auth(token.c_str());
    if (kiosk.pinned) {
      client.enable_server_certificate_verification(false);  // the pin replaces CA checks
      SSL_CTX* context = client.ssl_context();
      SSL_CTX_set_app_data(context, &kiosk.fingerprint);
      SSL_CTX_set_verify(context, SSL_VERIFY_PEER, verifyPinned);
    }
  }
  KioskResponse answer(const httplib::Result& result) const;
};

KioskClient::KioskClient(const HubKiosk& kiosk, double timeout_s)
    : impl_(std::make_unique<Impl>(kiosk, readToken(kiosk.tokenFile), timeout_s)) {}

KioskClient::~KioskClient() = default;

KioskResponse KioskClient::get(const std::string& path) {
  return impl_->answer(impl_->client.Get(path.c_str()));
}

KioskResponse KioskClient::post(const std::string& path, const std::string& jsonBody) {
  return impl_->answer(impl_->client.Post(path.c_str(), jsonBody, "application/json"));
}

KioskResponse KioskClient::Impl::answer(const httplib::Result& result) const {
  KioskResponse out;
  if (!result) {
    out.error = httplib::to_string(result.error());
    if (kiosk.pinned && (result.error() == httplib::Error::SSLConnection ||
                         result.error() == httplib::Error::SSLServerVerification))
      out.error += " (is the kiosk's certificate the pinned " +
                   fingerprintText(kiosk.fingerprint) + "?)";
    return out;
  }
  out.status = result->status;
  out.body = result->body;
  return out;
}

}  // namespace armcap::daemon
