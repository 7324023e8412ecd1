// armcapd's TLS identity: the key and self-signed certificate it makes for itself in the
// state folder ([api] tls = "self-signed"), and certificates' SHA-256 fingerprints in the
// form armcap-hub pins (daemon/hub/hub.md).
#pragma once

#include <string>
#include <vector>

namespace armcap::daemon {

/// A certificate and its private key as PEM, and the certificate's fingerprint.
struct TlsIdentity {
  std::string certificatePath;
  std::string keyPath;
  std::string certificatePem;
  std::string keyPem;
  std::string fingerprint;  ///< "SHA256:AB:CD:..." (certificateFingerprint)
  bool created = false;     ///< the certificate was made now (the key too, or kept)
};

/// STATE_DIR/tls-cert.pem and STATE_DIR/tls-key.pem: where the self-made identity lives.
std::string selfSignedCertificatePath(const std::string& stateDir);
std::string selfSignedKeyPath(const std::string& stateDir);

/// Loads STATE_DIR's self-made identity, or makes what is missing of it: a key (ECDSA P-256,
/// mode 0600) when there is none, and a certificate for it (self-signed, no expiry, subject
/// alternative names `names`: host names and IPv4/IPv6 literals) when there is none or the
/// key was just made. Each file is written whole and renamed into place (writeFileAtomically):
/// after a crash the next start finds the key alone and makes its certificate, so the key
/// once made is kept and only a new key changes the fingerprint. Files present but
/// unreadable, not PEM, not matching each other, or a key open to other users throw ApiError
/// naming the file and what to do; nothing present is ever overwritten.
TlsIdentity loadOrCreateSelfSignedTls(const std::string& stateDir, const std::vector<std::string>& names);

/// The SHA-256 of a PEM certificate's DER encoding as armcap-hub's `fingerprint` takes it,
/// "SHA256:AB:CD:..." (the same digits as `openssl x509 -noout -fingerprint -sha256`).
/// Throws ApiError "<origin>: not a PEM certificate" when it is not one.
std::string certificateFingerprint(const std::string& certificatePem, const std::string& origin);

}  // namespace armcap::daemon
