// Internal to armcap-hub: the clinic dashboard (daemon/hub/hub.md "Clinic dashboard"), its
// pages and JSON endpoints over HTTPS (or HTTP on loopback), served by libmicrohttpd on one
// internal thread with its own database connection. Every answer but the pages' files and
// the login needs a clinic user's login cookie.
#pragma once

#include <armcap/daemon/hub/hub_config.h>

#include <memory>

namespace armcap::daemon {

class HubDashboardServer {
 public:
  /// Listens on config.dashboardListen; throws std::runtime_error when it cannot (the
  /// address, or a certificate and key that do not load).
  explicit HubDashboardServer(const HubConfig& config);
  ~HubDashboardServer();
  HubDashboardServer(const HubDashboardServer&) = delete;
  HubDashboardServer& operator=(const HubDashboardServer&) = delete;

  int port() const;
  bool https() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace armcap::daemon
