// armcap-hub's configuration: one TOML file (daemon/hub/hub.md) parsed into plain structs.
#pragma once

#include <armcap/daemon/config.h>  // ConfigError

#include <array>
#include <string>
#include <vector>

namespace armcap::daemon {

/// One [[kiosks]] entry: a patient's armcapd the hub pulls.
struct HubKiosk {
  std::string name;       ///< the hub's key for it: letters, digits, '-', '_' (1-64)
  std::string patient;    ///< the patient's label, as the clinic knows them
  std::string url;        ///< "http://HOST:PORT" or "https://HOST:PORT" of its REST API
  std::string tokenFile;  ///< the kiosk's API token (its STATE_DIR/api.token), read per pull
  /// https: the SHA-256 of the kiosk's certificate (DER), which is pinned: no CA, no host
  /// name check; any other certificate is refused.
  std::array<unsigned char, 32> fingerprint{};
  bool pinned = false;  ///< a fingerprint was given (https needs one)
};

/// [hub]: the database and the pull schedule.
struct HubConfig {
  std::string database;             ///< libpq connection string ("host=/run/postgresql dbname=armcap_hub")
  double pullInterval_s = 300;      ///< each kiosk is pulled this often
  double backoffInitial_s = 30;     ///< the wait after a kiosk's first failed pull...
  double backoffMax_s = 3600;       ///< ...doubling with each further failure, up to this
  double requestTimeout_s = 30;     ///< connect and read timeout of each request to a kiosk
  int pageSize = 100;               ///< sessions per list request (1..1000)
  int samplesPageSize = 10000;      ///< samples per request of a session's samples (1..50000)
  std::string logLevel = "info";
  /// "IPV4:PORT" of the daemon's /metrics and /healthz (port 0 picks one, logged); "" = none.
  std::string metricsListen = "127.0.0.1:9810";
  /// "IPV4:PORT" of the clinic dashboard (port 0 picks one, logged); "" = none.
  std::string dashboardListen;
  /// PEM files of the dashboard's certificate (its chain) and key: HTTPS. Without them the
  /// dashboard speaks plain HTTP and may listen on 127.0.0.1 only (behind a local proxy).
  std::string dashboardCertificate;
  std::string dashboardKey;
  double loginLifetime_h = 12;  ///< a clinic user's login lasts this long
  double silentAfter_h = 24;    ///< a kiosk not pulled successfully for this long is silent
  std::vector<HubKiosk> kiosks;
};

/// Reads and validates FILE; throws ConfigError with one line naming the key.
HubConfig loadHubConfig(const std::string& path);
HubConfig parseHubConfig(const std::string& text, const std::string& fileName);

/// A kiosk's name: 1-64 letters, digits, '-' or '_' (the hub's key, and the dashboard's).
bool isKioskName(const std::string& name);

/// "SHA256:AB:CD:...", "sha256 Fingerprint=AB:CD:..." (openssl x509 -fingerprint -sha256)
/// or 64 hex digits with or without colons; false when it is none of them.
bool parseFingerprint(const std::string& text, std::array<unsigned char, 32>& out);
/// "AB:CD:..." (upper case, as openssl prints it).
std::string fingerprintText(const std::array<unsigned char, 32>& fingerprint);

/// The wait before the next attempt after `failures` failed pulls in a row (1, 2, ...):
/// backoffInitial_s doubled per further failure, at most backoffMax_s.
double backoffDelay_s(const HubConfig& config, int failures);

}  // namespace armcap::daemon
