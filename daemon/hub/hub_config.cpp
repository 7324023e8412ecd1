// Parses armcap-hub.toml (daemon/hub/hub.md) with the key-by-key reader armcapd.toml uses.
#include <armcap/daemon/hub/hub_config.h>

#include "../system/toml_table_reader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

namespace armcap::daemon {

bool parseFingerprint(const std::string& text, std::array<unsigned char, 32>& out) {
  std::string hex = text;
  const size_t equals = hex.rfind('=');
  if (equals != std::string::npos) {
    hex = hex.substr(equals + 1);
  } else if (hex.size() > 7) {
    std::string prefix = hex.substr(0, 7);
    std::transform(prefix.begin(), prefix.end(), prefix.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (prefix == "sha256:") hex = hex.substr(7);
  }
  hex.erase(std::remove(hex.begin(), hex.end(), ':'), hex.end());
  if (hex.size() != 64) return false;
  for (size_t i = 0; i < 32; ++i) {
    unsigned value = 0;
    for (int k = 0; k < 2; ++k) {
      const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(hex[2 * i + k])));
      if (c >= '0' && c <= '9') value = value * 16 + static_cast<unsigned>(c - '0');
      else if (c >= 'a' && c <= 'f') value = value * 16 + static_cast<unsigned>(c - 'a' + 10);
      else return false;
    }
    out[i] = static_cast<unsigned char>(value);
  }
  return true;
}

std::string fingerprintText(const std::array<unsigned char, 32>& fingerprint) {
  std::string out;
  char byte[4];
  for (unsigned char b : fingerprint) {
    std::snprintf(byte, sizeof byte, "%02X", b);
    if (!out.empty()) out += ':';
    out += byte;
  }
  return out;
}

double backoffDelay_s(const HubConfig& config, int failures) {
  if (failures <= 0) return 0;
  const double delay = config.backoffInitial_s * std::pow(2.0, std::min(failures - 1, 60));
  return std::min(delay, config.backoffMax_s);
}

namespace {


// "http://HOST:PORT" or "https://HOST:PORT" (an optional trailing "/"); no path: the API
// lives at the root.
std::string checkUrl(const std::string& url) {
  const bool https = url.rfind("https://", 0) == 0;
  if (!https && url.rfind("http://", 0) != 0) return "expected http://HOST:PORT or https://HOST:PORT";
  std::string rest = url.substr(https ? 8 : 7);
  if (!rest.empty() && rest.back() == '/') rest.pop_back();
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= rest.size())
    return "expected a port, as in https://10.8.0.2:8080";
  if (rest.find('/') != std::string::npos) return "a kiosk URL has no path";
  const std::string port = rest.substr(colon + 1);
  if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos ||
      std::stol(port) < 1 || std::stol(port) > 65535)
    return "port " + quoted(port) + " is not a number in 1-65535";
  return "";
}

void readHubConfig(const toml::table& root, const std::string& file, HubConfig& c) {
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (k != "hub" && k != "kiosks") throw ConfigError(file + ": [" + k + "]: unknown table");
    if (k == "hub" && !node.is_table()) throw ConfigError(file + ": hub: expected a table [hub]");
    if (k == "kiosks" && !node.is_array_of_tables())
      throw ConfigError(file + ": kiosks: expected tables [[kiosks]]");
  }
  TableReader hub(root["hub"].as_table(), file, "hub");
  hub.string("database", c.database);
  hub.number("pull_interval_s", c.pullInterval_s, 0.1, 7 * 86400);
  hub.number("backoff_initial_s", c.backoffInitial_s, 0.1, 86400);
  hub.number("backoff_max_s", c.backoffMax_s, 0.1, 7 * 86400);
  hub.number("request_timeout_s", c.requestTimeout_s, 0.5, 3600);
  hub.integer("page_size", c.pageSize, 1, 1000);
  hub.integer("samples_page_size", c.samplesPageSize, 1, 50000);
  hub.string("log_level", c.logLevel, {"error", "warning", "info", "debug"});
  hub.string("metrics_listen", c.metricsListen);
  hub.string("dashboard_listen", c.dashboardListen);
  hub.string("dashboard_certificate", c.dashboardCertificate);
  hub.string("dashboard_key", c.dashboardKey);
  hub.number("login_lifetime_h", c.loginLifetime_h, 0.1, 24 * 31);
  hub.number("silent_after_h", c.silentAfter_h, 0.1, 24 * 365);
  hub.rejectUnknown();
  if (c.dashboardCertificate.empty() != c.dashboardKey.empty())
    hub.fail(c.dashboardKey.empty() ? "dashboard_key" : "dashboard_certificate",
             "HTTPS needs both dashboard_certificate and dashboard_key");
  if (!c.dashboardListen.empty() && c.dashboardCertificate.empty() &&
      c.dashboardListen.rfind("127.0.0.1:", 0) != 0)
    hub.fail("dashboard_listen", "without dashboard_certificate and dashboard_key the dashboard "
                                 "speaks plain HTTP: listen on 127.0.0.1 only (behind a reverse "
                                 "proxy on this host), got " + quoted(c.dashboardListen));
  if (c.database.empty())
    hub.fail("database", "the PostgreSQL connection string is required (\"host=/run/postgresql "
                         "dbname=armcap_hub\")");
  if (c.backoffMax_s < c.backoffInitial_s)
    hub.fail("backoff_max_s", "must not be below backoff_initial_s");

  const toml::array* kiosks = root["kiosks"].as_array();
  std::set<std::string> names;
  for (size_t i = 0; kiosks && i < kiosks->size(); ++i) {
    TableReader t((*kiosks)[i].as_table(), file, "kiosks " + std::to_string(i + 1));
    HubKiosk k;
    std::string fingerprint;
    t.string("name", k.name);
    t.string("patient", k.patient);
    t.string("url", k.url);
    t.string("token_file", k.tokenFile);
    t.string("fingerprint", fingerprint);
    t.rejectUnknown();
    if (!isKioskName(k.name))
      t.fail("name", "expected 1-64 letters, digits, '-' or '_', got " + quoted(k.name));
    if (!names.insert(k.name).second) t.fail("name", quoted(k.name) + " is listed twice");
    if (k.patient.empty()) t.fail("patient", "the patient's label is required");
    if (const std::string bad = checkUrl(k.url); !bad.empty())
      t.fail("url", bad + ", got " + quoted(k.url));
    if (k.url.back() == '/') k.url.pop_back();
    if (k.tokenFile.empty()) t.fail("token_file", "the kiosk's API token file is required");
    if (!fingerprint.empty()) {
      if (!parseFingerprint(fingerprint, k.fingerprint))
        t.fail("fingerprint", "expected the certificate's SHA-256 as 64 hex digits (\"SHA256:AB:CD:...\"), got " +
                                  quoted(fingerprint));
      k.pinned = true;
    }
    if (k.url.rfind("https://", 0) == 0 && !k.pinned)
      t.fail("fingerprint", "an https kiosk needs its certificate's SHA-256 fingerprint (armcapd --fingerprint "
                            "prints it; openssl x509 -noout -fingerprint -sha256 -in CERT)");
    if (k.url.rfind("http://", 0) == 0 && k.pinned)
      t.fail("fingerprint", "a fingerprint pins a certificate: the url must be https://");
    c.kiosks.push_back(std::move(k));
  }
}

}  // namespace

bool isKioskName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_';
  });
}

HubConfig parseHubConfig(const std::string& text, const std::string& fileName) {
  HubConfig config;
  readHubConfig(parseToml(text, fileName), fileName, config);
  return config;
}

HubConfig loadHubConfig(const std::string& path) {
  return parseHubConfig(readConfigFile(path), path);
}

}  // namespace armcap::daemon
