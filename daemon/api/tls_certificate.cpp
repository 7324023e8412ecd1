// armcapd's self-made TLS key and certificate, and certificate fingerprints, on GnuTLS (the
// library libmicrohttpd serves HTTPS with).
#include <armcap/daemon/tls_certificate.h>

#include <armcap/daemon/api_server.h>
#include <armcap/daemon/state_file.h>

#include <arpa/inet.h>
#include <gnutls/crypto.h>
#include <gnutls/gnutls.h>
#include <gnutls/x509.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>

namespace armcap::daemon {

namespace {

struct KeyDeleter {
  void operator()(gnutls_x509_privkey_int* key) const { gnutls_x509_privkey_deinit(key); }
};
struct CertificateDeleter {
  void operator()(gnutls_x509_crt_int* certificate) const { gnutls_x509_crt_deinit(certificate); }
};
using Key = std::unique_ptr<gnutls_x509_privkey_int, KeyDeleter>;
using Certificate = std::unique_ptr<gnutls_x509_crt_int, CertificateDeleter>;

void check(int result, const std::string& what) {
  if (result < 0) throw ApiError(what + ": " + gnutls_strerror(result));
}

gnutls_datum_t datumOf(const std::string& text) {
  return {reinterpret_cast<unsigned char*>(const_cast<char*>(text.data())),
          static_cast<unsigned int>(text.size())};
}

// GnuTLS's exported buffers, copied out and freed.
std::string taken(gnutls_datum_t& datum) {
  std::string out(reinterpret_cast<const char*>(datum.data), datum.size);
  gnutls_free(datum.data);
  datum.data = nullptr;
  return out;
}

Key newKey() {
  gnutls_x509_privkey_t raw = nullptr;
  check(gnutls_x509_privkey_init(&raw), "TLS key");
  return Key(raw);
}

Certificate newCertificate() {
  gnutls_x509_crt_t raw = nullptr;
  check(gnutls_x509_crt_init(&raw), "TLS certificate");
  return Certificate(raw);
}

Certificate importCertificate(const std::string& pem, const std::string& origin) {
  Certificate certificate = newCertificate();
  const gnutls_datum_t datum = datumOf(pem);
  if (pem.find("-----BEGIN CERTIFICATE-----") == std::string::npos ||
      gnutls_x509_crt_import(certificate.get(), &datum, GNUTLS_X509_FMT_PEM) < 0)
    throw ApiError(origin + ": not a PEM certificate");
  return certificate;
}

std::string fingerprintOf(gnutls_x509_crt_t certificate) {
  unsigned char digest[32];
  size_t size = sizeof digest;
  check(gnutls_x509_crt_get_fingerprint(certificate, GNUTLS_DIG_SHA256, digest, &size),
        "TLS certificate fingerprint");
  std::string out = "SHA256:";
  char byte[4];
  for (size_t i = 0; i < size; ++i) {
    std::snprintf(byte, sizeof byte, i == 0 ? "%02X" : ":%02X", digest[i]);
    out += byte;
  }
  return out;
}

// The public key's SHA-256 identifier: the same for a key and the certificate made for it.
std::string keyIdOf(gnutls_x509_privkey_t key) {
  unsigned char id[64];
  size_t size = sizeof id;
  check(gnutls_x509_privkey_get_key_id(key, GNUTLS_KEYID_USE_SHA256, id, &size), "TLS key id");
  return std::string(reinterpret_cast<const char*>(id), size);
}

std::string keyIdOf(gnutls_x509_crt_t certificate) {
  unsigned char id[64];
  size_t size = sizeof id;
  check(gnutls_x509_crt_get_key_id(certificate, GNUTLS_KEYID_USE_SHA256, id, &size),
        "TLS certificate key id");
  return std::string(reinterpret_cast<const char*>(id), size);
}

// False when the file does not exist; throws when it exists and cannot be read.
bool readFile(const std::string& path, std::string& text) {
  if (::access(path.c_str(), F_OK) != 0) return false;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ApiError(path + ": cannot read it: " + std::strerror(errno));
  std::stringstream whole;
  whole << in.rdbuf();
  text = whole.str();
  return true;
}

Key makeKey() {
  Key key = newKey();
  check(gnutls_x509_privkey_generate(key.get(), GNUTLS_PK_ECDSA,
                                     GNUTLS_CURVE_TO_BITS(GNUTLS_ECC_CURVE_SECP256R1), 0),
        "making the TLS key");
  return key;
}

std::string keyPemOf(gnutls_x509_privkey_t key) {
  gnutls_datum_t out{};
  check(gnutls_x509_privkey_export2_pkcs8(key, GNUTLS_X509_FMT_PEM, nullptr, GNUTLS_PKCS_PLAIN, &out),
        "exporting the TLS key");
  return taken(out);
}

// Self-signed, for a pin rather than a CA: no expiry (RFC 5280's 99991231235959Z), a server
// certificate that signs nothing else.
std::string makeCertificatePem(gnutls_x509_privkey_t key, const std::vector<std::string>& names) {
  Certificate certificate = newCertificate();
  gnutls_x509_crt_t c = certificate.get();
  check(gnutls_x509_crt_set_version(c, 3), "TLS certificate version");
  unsigned char serial[16];
  check(gnutls_rnd(GNUTLS_RND_NONCE, serial, sizeof serial), "TLS certificate serial");
  serial[0] &= 0x7f;  // a positive INTEGER
  check(gnutls_x509_crt_set_serial(c, serial, sizeof serial), "TLS certificate serial");
  // A day back: a client whose clock runs a little behind the kiosk's still accepts it.
  check(gnutls_x509_crt_set_activation_time(c, std::time(nullptr) - 86400), "TLS certificate time");
  check(gnutls_x509_crt_set_expiration_time(c, static_cast<time_t>(-1)), "TLS certificate expiry");
  const std::string commonName = names.empty() ? "armcapd" : "armcapd " + names.front();
  check(gnutls_x509_crt_set_dn_by_oid(c, GNUTLS_OID_X520_COMMON_NAME, 0, commonName.data(),
                                      static_cast<unsigned>(commonName.size())),
        "TLS certificate name");
  check(gnutls_x509_crt_set_key(c, key), "TLS certificate key");
  check(gnutls_x509_crt_set_basic_constraints(c, 0, -1), "TLS certificate constraints");
  check(gnutls_x509_crt_set_key_usage(c, GNUTLS_KEY_DIGITAL_SIGNATURE), "TLS certificate key usage");
  check(gnutls_x509_crt_set_key_purpose_oid(c, GNUTLS_KP_TLS_WWW_SERVER, 0), "TLS certificate purpose");
  const std::string keyId = keyIdOf(key);
  check(gnutls_x509_crt_set_subject_key_id(c, keyId.data(), std::min<size_t>(keyId.size(), 20)),
        "TLS certificate key id");
  for (const std::string& name : names) {
    unsigned char address[16];
    if (::inet_pton(AF_INET, name.c_str(), address) == 1)
      check(gnutls_x509_crt_set_subject_alt_name(c, GNUTLS_SAN_IPADDRESS, address, 4, GNUTLS_FSAN_APPEND),
            "TLS certificate address " + name);
    else if (::inet_pton(AF_INET6, name.c_str(), address) == 1)
      check(gnutls_x509_crt_set_subject_alt_name(c, GNUTLS_SAN_IPADDRESS, address, 16, GNUTLS_FSAN_APPEND),
            "TLS certificate address " + name);
    else if (!name.empty())
      check(gnutls_x509_crt_set_subject_alt_name(c, GNUTLS_SAN_DNSNAME, name.data(),
                                                 static_cast<unsigned>(name.size()), GNUTLS_FSAN_APPEND),
            "TLS certificate name " + name);
  }
  check(gnutls_x509_crt_sign2(c, c, key, GNUTLS_DIG_SHA256, 0), "signing the TLS certificate");
  gnutls_datum_t out{};
  check(gnutls_x509_crt_export2(c, GNUTLS_X509_FMT_PEM, &out), "exporting the TLS certificate");
  return taken(out);
}

void write(const std::string& path, const std::string& text, const char* what, unsigned mode) {
  try {
    writeFileAtomically(path, text, what, mode);
  } catch (const std::runtime_error& e) {
    throw ApiError(e.what());
  }
}

}  // namespace

std::string selfSignedCertificatePath(const std::string& stateDir) { return stateDir + "/tls-cert.pem"; }
std::string selfSignedKeyPath(const std::string& stateDir) { return stateDir + "/tls-key.pem"; }

std::string certificateFingerprint(const std::string& certificatePem, const std::string& origin) {
  return fingerprintOf(importCertificate(certificatePem, origin).get());
}

TlsIdentity loadOrCreateSelfSignedTls(const std::string& stateDir, const std::vector<std::string>& names) {
  TlsIdentity id;
  id.certificatePath = selfSignedCertificatePath(stateDir);
  id.keyPath = selfSignedKeyPath(stateDir);
  const std::string remedy = " (remove " + id.keyPath + " and " + id.certificatePath +
                             " for a new key and certificate: the hub's pin must change then)";

  Key key = newKey();
  if (readFile(id.keyPath, id.keyPem)) {
    // A key other users can read is a key they have: refused, as the API token.
    struct stat info {};
    if (::stat(id.keyPath.c_str(), &info) == 0 && (info.st_mode & 0077) != 0) {
      char mode[8];
      std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(info.st_mode & 07777));
      throw ApiError(id.keyPath + ": the TLS key is open to other users (mode " + mode +
                     "): chmod 600 it");
    }
    const gnutls_datum_t datum = datumOf(id.keyPem);
    if (gnutls_x509_privkey_import2(key.get(), &datum, GNUTLS_X509_FMT_PEM, nullptr, 0) < 0)
      throw ApiError(id.keyPath + ": not a PEM private key" + remedy);
  } else {
    key = makeKey();
    id.keyPem = keyPemOf(key.get());
    // A certificate without its key is no use: the new key gets a new certificate.
    id.created = true;
    write(id.keyPath, id.keyPem, "TLS key", 0600);
  }

  if (!id.created && readFile(id.certificatePath, id.certificatePem)) {
    const Certificate certificate = importCertificate(id.certificatePem, id.certificatePath + remedy);
    if (keyIdOf(certificate.get()) != keyIdOf(key.get()))
      throw ApiError(id.certificatePath + ": not the certificate of " + id.keyPath + remedy);
    id.fingerprint = fingerprintOf(certificate.get());
    return id;
  }
  id.certificatePem = makeCertificatePem(key.get(), names);
  id.created = true;
  write(id.certificatePath, id.certificatePem, "TLS certificate", 0644);
  id.fingerprint = certificateFingerprint(id.certificatePem, id.certificatePath);
  return id;
}

}  // namespace armcap::daemon
