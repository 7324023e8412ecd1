// The clinic dashboard's HTTP server (hub_dashboard_server.h). The JSON comes whole from
// PostgreSQL (HubDatabase::patientsJson and the like); this file routes, authenticates and
// bounds: small per-connection memory, few connections, a 4 KiB request body at most.
#include "hub_dashboard_server.h"

#include "hub_dashboard_assets.h"
#include "hub_http.h"
#include "hub_passwords.h"

#include <armcap/daemon/hub/hub_database.h>
#include <armcap/daemon/log.h>

#include <microhttpd.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace armcap::daemon {

namespace {

using json = nlohmann::json;

constexpr const char* kCookie = "armcap_hub_login";
constexpr size_t kMaxBody_bytes = 4096;
constexpr const char* kTlsPriorities =
    "NORMAL:-VERS-ALL:+VERS-TLS1.3:+VERS-TLS1.2:-KX-ALL:+ECDHE-ECDSA:+ECDHE-RSA:"
    "-CIPHER-ALL:+AES-256-GCM:+AES-128-GCM:+CHACHA20-POLY1305:-MAC-ALL:+AEAD";

std::string readPem(const std::string& path, const char* key) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in || text.str().empty())
    throw std::runtime_error(std::string("[hub] ") + key + ": cannot read " + path);
  return text.str();
}

struct Answer {
  unsigned int status = 200;
  std::string body;
  std::string type = "application/json";
  std::string cookie;  // a Set-Cookie value, "" = none
};

Answer ok(std::string body) {
  Answer a;
  a.body = std::move(body);
  return a;
}

Answer error(unsigned int status, const std::string& message) {
  Answer a = ok(json{{"error", message}}.dump());
  a.status = status;
  return a;
}

// One request as it arrives: its body, bounded.
struct Request {
  std::string body;
  bool tooLarge = false;
};

}  // namespace

struct HubDashboardServer::Impl {
  std::string database;
  double loginLifetime_s = 0;
  double silentAfter_s = 0;
  bool tls = false;
  std::string certificatePem, keyPem;
  std::unique_ptr<HubDatabase> connection;  // the MHD thread's own, opened at need
  std::string unknownUserHash;               // of a random password, made at the first login
  MHD_Daemon* mhd = nullptr;
  int port = 0;

  HubDatabase& db() {
    if (!connection) connection = std::make_unique<HubDatabase>(database);
    return *connection;
  }

  std::string loginCookie(const std::string& token, double maxAge_s) const {
    return std::string(kCookie) + "=" + token + "; Path=/; HttpOnly; SameSite=Strict; Max-Age=" +
           std::to_string(static_cast<long long>(maxAge_s)) + (tls ? "; Secure" : "");
  }

  Answer login(const std::string& body) {
    const json request = json::parse(body, nullptr, false);
    if (!request.is_object() || !request.contains("name") || !request["name"].is_string() ||
        !request.contains("password") || !request["password"].is_string())
      return error(400, "expected {\"name\": \"...\", \"password\": \"...\"}");
    const std::string name = request["name"].get<std::string>();
    const std::optional<std::string> hash = isClinicUserName(name) ? db().clinicUserHash(name) : std::nullopt;
    // An unknown user costs the same hash as a known one: the answer's time tells nothing.
    if (unknownUserHash.empty()) unknownUserHash = hashPassword(newLoginToken());
    const bool matches = passwordMatches(request["password"].get<std::string>(),
                                         hash ? *hash : unknownUserHash);
    if (!hash || !matches) {
      logWarning("hub: dashboard: refused a login as %s",
                 isClinicUserName(name) ? ("\"" + name + "\"").c_str() : "an impossible user name");
      return error(401, "wrong user name or password");
    }
    const std::string token = newLoginToken();
    db().storeLogin(token, name, loginLifetime_s);
    logInfo("hub: dashboard: %s logged in", name.c_str());
    Answer a = ok(json{{"user", name}}.dump());
    a.cookie = loginCookie(token, loginLifetime_s);
    return a;
  }

  Answer route(MHD_Connection* c, const std::string& url, const std::string& method,
               const Request& request) {
    for (size_t i = 0; i < api::kHubDashboardAssetCount; ++i) {
      const api::DashboardAsset& asset = api::kHubDashboardAssets[i];
      if (url == asset.path || (url == "/" && std::strcmp(asset.path, "/index.html") == 0)) {
        if (method != "GET" && method != "HEAD") return error(405, "GET only");
        Answer a = ok(std::string(asset.data, asset.size));
        a.type = asset.contentType;
        return a;
      }
    }
    if (url.rfind("/api/", 0) != 0) return error(404, "not found");
    if (request.tooLarge) return error(413, "the request body is larger than 4 KiB");
    const char* cookie = MHD_lookup_connection_value(c, MHD_COOKIE_KIND, kCookie);
    const std::string token = cookie ? cookie : "";
    if (url == "/api/login") {
      if (method != "POST") return error(405, "POST only");
      return login(request.body);
    }
    if (url == "/api/logout") {
      if (method != "POST") return error(405, "POST only");
      if (!token.empty()) db().endLogin(token);
      Answer a = ok("{}");
      a.cookie = loginCookie("", 0);
      return a;
    }
    const std::optional<std::string> user =
        token.size() == 64 ? db().loginUser(token) : std::nullopt;
    if (!user) return error(401, "log in first");
    if (method != "GET" && method != "HEAD") return error(405, "GET only");
    if (url == "/api/me") return ok(json{{"user", *user}}.dump());
    if (url == "/api/patients") return ok(db().patientsJson(silentAfter_s));
    const std::string patients = "/api/patients/", sessions = "/api/sessions/";
    if (url.rfind(patients, 0) == 0) {
      const std::string name = url.substr(patients.size());
      if (!isKioskName(name)) return error(400, "not a kiosk name: 1-64 letters, digits, '-', '_'");
      const std::optional<std::string> patient = db().patientJson(name);
      return patient ? ok(*patient) : error(404, "no kiosk " + name);
    }
    if (url.rfind(sessions, 0) == 0) {
      const std::string uid = url.substr(sessions.size());
      if (!isSessionUid(uid)) return error(400, "not a session uid (8-4-4-4-12 hex digits)");
      const std::optional<std::string> session = db().sessionJson(uid);
      return session ? ok(*session) : error(404, "the hub holds no session " + uid);
    }
    return error(404, "not found");
  }

  static MHD_Result answer(void* cls, MHD_Connection* c, const char* url, const char* method,
                           const char*, const char* uploadData, size_t* uploadSize, void** context) {
    auto* self = static_cast<Impl*>(cls);
    if (*context == nullptr) {  // the head is in; the body (if any) comes next
      *context = new Request;
      return MHD_YES;
    }
    auto* request = static_cast<Request*>(*context);
    if (*uploadSize != 0) {
      if (request->body.size() + *uploadSize > kMaxBody_bytes) request->tooLarge = true;
      else request->body.append(uploadData, *uploadSize);
      *uploadSize = 0;
      return MHD_YES;
    }
    Answer a;
    try {
      a = self->route(c, url, method, *request);
    } catch (const HubDatabaseError& e) {
      logWarning("hub: dashboard: %s", e.what());
      if (e.connectionLost()) self->connection.reset();
      a = error(503, "the hub's database does not answer");
    } catch (const std::exception& e) {
      logWarning("hub: dashboard: %s", e.what());
      a = error(500, "internal error");
    }
    MHD_Response* response =
        MHD_create_response_from_buffer(a.body.size(), a.body.data(), MHD_RESPMEM_MUST_COPY);
    MHD_add_response_header(response, "Content-Type", a.type.c_str());
    MHD_add_response_header(response, "Cache-Control", "no-store");
    MHD_add_response_header(response, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(response, "X-Frame-Options", "DENY");
    MHD_add_response_header(response, "Content-Security-Policy",
                            "default-src 'self'; frame-ancestors 'none'");
    if (self->tls) MHD_add_response_header(response, "Strict-Transport-Security", "max-age=31536000");
    if (!a.cookie.empty()) MHD_add_response_header(response, "Set-Cookie", a.cookie.c_str());
    const MHD_Result queued = MHD_queue_response(c, a.status, response);
    MHD_destroy_response(response);
    return queued;
  }

  static void completed(void*, MHD_Connection*, void** context, MHD_RequestTerminationCode) {
    delete static_cast<Request*>(*context);
    *context = nullptr;
  }
};

HubDashboardServer::HubDashboardServer(const HubConfig& config) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.database = config.database;
  d.loginLifetime_s = config.loginLifetime_h * 3600;
  d.silentAfter_s = config.silentAfter_h * 3600;
  d.tls = !config.dashboardCertificate.empty();
  sockaddr_in address = parseListenAddress(config.dashboardListen, "dashboard_listen");
  std::vector<MHD_OptionItem> options = {
      {MHD_OPTION_SOCK_ADDR, 0, &address},
      {MHD_OPTION_CONNECTION_LIMIT, 32, nullptr},
      {MHD_OPTION_PER_IP_CONNECTION_LIMIT, 16, nullptr},
      {MHD_OPTION_CONNECTION_MEMORY_LIMIT, 32 * 1024, nullptr},
      {MHD_OPTION_CONNECTION_TIMEOUT, 15, nullptr},
      {MHD_OPTION_NOTIFY_COMPLETED, reinterpret_cast<intptr_t>(&Impl::completed), nullptr},
  };
  if (d.tls) {
    d.certificatePem = readPem(config.dashboardCertificate, "dashboard_certificate");
    d.keyPem = readPem(config.dashboardKey, "dashboard_key");
    options.push_back({MHD_OPTION_HTTPS_MEM_CERT, 0, d.certificatePem.data()});
    options.push_back({MHD_OPTION_HTTPS_MEM_KEY, 0, d.keyPem.data()});
    options.push_back({MHD_OPTION_HTTPS_PRIORITIES, 0, const_cast<char*>(kTlsPriorities)});
  }
  options.push_back({MHD_OPTION_END, 0, nullptr});
  d.mhd = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | (d.tls ? MHD_USE_TLS : 0),
                           0, nullptr, nullptr, &Impl::answer, &d, MHD_OPTION_ARRAY, options.data(),
                           MHD_OPTION_END);
  if (!d.mhd) {
    if (d.tls)
      throw std::runtime_error("[hub] dashboard_certificate " + config.dashboardCertificate +
                               " / dashboard_key " + config.dashboardKey +
                               ": not a matching PEM certificate and private key (or " +
                               config.dashboardListen + " is in use)");
    throw std::runtime_error("[hub] dashboard_listen " + config.dashboardListen +
                             ": cannot listen (address in use?)");
  }
  const MHD_DaemonInfo* info = MHD_get_daemon_info(d.mhd, MHD_DAEMON_INFO_BIND_PORT);
  d.port = info ? info->port : 0;
}

HubDashboardServer::~HubDashboardServer() {
  if (impl_->mhd) MHD_stop_daemon(impl_->mhd);
}

int HubDashboardServer::port() const { return impl_->port; }
bool HubDashboardServer::https() const { return impl_->tls; }

}  // namespace armcap::daemon
