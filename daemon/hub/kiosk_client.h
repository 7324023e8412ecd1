// Internal to armcap-hub: requests to one kiosk's REST API with its bearer token, over
// HTTP or over HTTPS with the kiosk's certificate pinned by its SHA-256 fingerprint.
#pragma once

#include <armcap/daemon/hub/hub_config.h>

#include <memory>
#include <string>

namespace armcap::daemon {

/// One answer: status 0 means none came (error says why: refused, timed out, the
/// certificate did not match the pin, ...).
struct KioskResponse {
  int status = 0;
  std::string body;
  std::string error;
};

class KioskClient {
 public:
  /// Reads the token file (throws ConfigError when it cannot); connects lazily, keep-alive.
  KioskClient(const HubKiosk& kiosk, double timeout_s);
  ~KioskClient();
  KioskClient(const KioskClient&) = delete;
  KioskClient& operator=(const KioskClient&) = delete;

  KioskResponse get(const std::string& path);
  /// POST with a JSON body.
  KioskResponse post(const std::string& path, const std::string& jsonBody);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace armcap::daemon
