// The hub's metrics endpoint: every answer computed from the database at scrape time, so it
// says what the hub holds, also across restarts. Bounded like armcapd's server in the small:
// a fixed memory pool per connection, few connections, an idle timeout.
#include "hub_metrics_server.h"

#include "hub_http.h"

#include <armcap/daemon/hub/hub_database.h>
#include <armcap/daemon/log.h>

#include <microhttpd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace armcap::daemon {

namespace {

void metric(std::string& out, const char* name, const char* type, const char* help) {
  out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
}

void sample(std::string& out, const std::string& name, const std::string& kiosk, double value) {
  char text[64];
  if (std::isinf(value)) std::snprintf(text, sizeof text, " +Inf\n");
  else std::snprintf(text, sizeof text, " %.9g\n", value);
  out += name + (kiosk.empty() ? "" : "{kiosk=\"" + kiosk + "\"}") + text;
}

// The exposition text; database null or failing: armcap_hub_database_up 0 alone.
std::string hubMetricsText(HubDatabase* database) {
  std::string out;
  metric(out, "armcap_hub_database_up", "gauge", "1 while the hub's PostgreSQL database answers");
  std::vector<HubKioskMetrics> kiosks;
  bool up = database != nullptr;
  if (database) {
    try {
      kiosks = database->kioskMetrics();
    } catch (const HubDatabaseError&) {
      up = false;
    }
  }
  sample(out, "armcap_hub_database_up", "", up);
  if (!up) return out;
  metric(out, "armcap_hub_kiosk_up", "gauge", "1 when the kiosk's last pull succeeded");
  for (const auto& k : kiosks) sample(out, "armcap_hub_kiosk_up", k.name, k.failures == 0 && k.everPulled);
  metric(out, "armcap_hub_kiosk_failures", "gauge", "Failed pulls of the kiosk in a row");
  for (const auto& k : kiosks) sample(out, "armcap_hub_kiosk_failures", k.name, k.failures);
  metric(out, "armcap_hub_last_good_pull_age_seconds", "gauge",
         "Seconds since the kiosk's last successful pull (+Inf: never)");
  for (const auto& k : kiosks)
    sample(out, "armcap_hub_last_good_pull_age_seconds", k.name,
           k.everPulled ? k.lastGoodPullAge_s : INFINITY);
  metric(out, "armcap_hub_sessions", "gauge", "Sessions of the kiosk held by the hub");
  for (const auto& k : kiosks) sample(out, "armcap_hub_sessions", k.name, static_cast<double>(k.sessionsHeld));
  metric(out, "armcap_hub_sessions_pulled_total", "counter",
         "Sessions stored from the kiosk, repeats of changed sessions included");
  for (const auto& k : kiosks)
    sample(out, "armcap_hub_sessions_pulled_total", k.name, static_cast<double>(k.sessionsPulled));
  metric(out, "armcap_hub_pull_errors_total", "counter", "Pulls of the kiosk that failed");
  for (const auto& k : kiosks)
    sample(out, "armcap_hub_pull_errors_total", k.name, static_cast<double>(k.pullErrors));
  return out;
}

}  // namespace

struct HubMetricsServer::Impl {
  std::string database;
  std::unique_ptr<HubDatabase> connection;  // the MHD thread's own, opened at need
  MHD_Daemon* mhd = nullptr;
  int port = 0;

  std::string text() {
    try {
      if (!connection) connection = std::make_unique<HubDatabase>(database);
    } catch (const HubDatabaseError& e) {
      logWarning("hub: metrics: %s", e.what());
    }
    std::string out = hubMetricsText(connection.get());
    if (out.find("armcap_hub_database_up 0") != std::string::npos) connection.reset();
    return out;
  }

  static MHD_Result answer(void* cls, MHD_Connection* c, const char* url, const char* method,
                           const char*, const char*, size_t*, void** context) {
    if (*context == nullptr) {  // the head is in; answer on the next call
      *context = c;
      return MHD_YES;
    }
    auto* self = static_cast<Impl*>(cls);
    std::string body;
    unsigned int status = 200;
    const char* type = "text/plain; version=0.0.4; charset=utf-8";
    if (std::strcmp(method, "GET") != 0 && std::strcmp(method, "HEAD") != 0) {
      status = 405;
      body = "GET only\n";
    } else if (std::strcmp(url, "/metrics") == 0) {
      body = self->text();
    } else if (std::strcmp(url, "/healthz") == 0) {
      body = "{\"status\":\"ok\"}";
      type = "application/json";
    } else {
      status = 404;
      body = "not found\n";
    }
    MHD_Response* response = MHD_create_response_from_buffer(body.size(), body.data(), MHD_RESPMEM_MUST_COPY);
    MHD_add_response_header(response, "Content-Type", type);
    const MHD_Result queued = MHD_queue_response(c, status, response);
    MHD_destroy_response(response);
    return queued;
  }
};

HubMetricsServer::HubMetricsServer(const std::string& listen, const std::string& database)
    : impl_(std::make_unique<Impl>()) {
  impl_->database = database;
  sockaddr_in address = parseListenAddress(listen, "metrics_listen");
  impl_->mhd = MHD_start_daemon(
      MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL, 0, nullptr, nullptr, &Impl::answer,
      impl_.get(), MHD_OPTION_SOCK_ADDR, reinterpret_cast<sockaddr*>(&address),
      MHD_OPTION_CONNECTION_LIMIT, 16u, MHD_OPTION_PER_IP_CONNECTION_LIMIT, 8u,
      MHD_OPTION_CONNECTION_MEMORY_LIMIT, static_cast<size_t>(16 * 1024),
      MHD_OPTION_CONNECTION_TIMEOUT, 10u, MHD_OPTION_END);
  if (!impl_->mhd)
    throw std::runtime_error("[hub] metrics_listen " + listen + ": cannot listen (address in use?)");
  const MHD_DaemonInfo* info = MHD_get_daemon_info(impl_->mhd, MHD_DAEMON_INFO_BIND_PORT);
  impl_->port = info ? info->port : 0;
}

HubMetricsServer::~HubMetricsServer() {
  if (impl_->mhd) MHD_stop_daemon(impl_->mhd);
}

int HubMetricsServer::port() const { return impl_->port; }

}  // namespace armcap::daemon
