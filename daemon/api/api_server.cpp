// armcapd's HTTP(S) server over libmicrohttpd: bounded connections, routes, bearer auth, TLS,
// the dashboard. The one file that includes microhttpd.h (house style: one vendor header,
// one .cpp).
//
// Where the bounds live:
// - armcapd accepts the connections itself (a poll loop on its own thread), so it counts
//   them in all and per client address, answers 503 to one too many (after first closing
//   the longest-waiting connection that has not sent a whole request yet, if there is one:
//   slow clients cannot lock out a fast one) and closes a connection whose request has not
//   arrived whole within requestTimeout_s of its start (slowloris).
// - libmicrohttpd reads each connection into a fixed memory pool (kConnectionPool_bytes): a
//   header block that does not fit is refused with 431 before anything else is allocated; the
//   first call of the request handler refuses more than maxHeaderCount fields or
//   maxHeaderBytes (431), a NUL in a field (400), a missing or wrong token (401) and a
//   declared body over maxBody_bytes (413), all before a byte of the body is read (so
//   "Expect: 100-continue" gets its 100 only after them). A chunked body counts against the
//   same limit as it arrives.
// - One event thread does all socket I/O; a whole request goes to one of `threads` workers
//   (its connection suspended meanwhile), so a worker never waits for a slow client.
#include <armcap/daemon/api_server.h>

#include <armcap/daemon/log.h>
#include <armcap/daemon/tls_certificate.h>

#include "api_views.h"
#include "dashboard_assets.h"

#include <microhttpd.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <list>
#include <mutex>
#include <limits>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>
#include <vector>

namespace armcap::daemon {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr const char* kJson = "application/json";

// libmicrohttpd's per-connection pool: the request line, the header block and the read
// buffer all live in it. Twice maxHeaderBytes' default, so that armcapd's own 431 (with its
// JSON body) answers a block over the limit before the pool's does.
constexpr size_t kConnectionPool_bytes = 32 * 1024;

// A connection that has waited this long for its request may be closed to make room for a
// new one; younger ones are spared (a burst of honest clients does not evict itself).
constexpr double kEvictableAfter_s = 0.25;

// TLS 1.2 with forward-secret key exchange and AEAD ciphers only (no static RSA, no CBC, no
// SHA-1 MACs); TLS 1.3 as GnuTLS offers it (all its suites are both). TLS 1.0/1.1 are off.
constexpr const char* kTlsPriorities =
    "NORMAL:-VERS-ALL:+VERS-TLS1.3:+VERS-TLS1.2:-KX-ALL:+ECDHE-ECDSA:+ECDHE-RSA:"
    "-CIPHER-ALL:+AES-256-GCM:+AES-128-GCM:+CHACHA20-POLY1305:-MAC-ALL:+AEAD";

// Waits of HTTP workers for the daemon loop's answer; stop() wakes them all (503) so
// shutdown never waits for a loop that is no longer running. Shared with the reply
// callbacks, which may arrive after the server is gone.
struct WaitHub {
  std::mutex mutex;
  std::condition_variable changed;
  bool stopping = false;
};

struct PendingReply {
  bool done = false;
  CommandReply reply;
};

// One request as the routes see it (the path and parameters percent-decoded).
struct Request {
  std::string method;
  std::string path;
  std::vector<std::pair<std::string, std::string>> params;
  std::string body;
  std::smatch matches;
};

struct Response {
  int status = 200;
  std::string body;
  std::string contentType;
  std::vector<std::pair<std::string, std::string>> headers;
  bool close = false;  // Connection: close (refusals: the rest of the stream is not read)

  void setContent(std::string text, const char* type) {
    body = std::move(text);
    contentType = type;
  }
};

void sendError(Response& res, int status, const std::string& error, const std::string& detail) {
  res.status = status;
  res.setContent(api::errorJson(error, detail), kJson);
}

// One exported file of daemon/armcap/cli.md: its media type (OpenSim's .trc/.mot are
// tab-separated text).
const char* fileContentType(const std::string& name) {
  if (name == "angles.csv") return "text/csv; charset=utf-8";
  if (name == "report.json" || name == "metrics.json") return "application/json";
  return "text/plain; charset=utf-8";
}

// "127.0.0.1:8080", "[::1]:0", "0.0.0.0:443" -> host and port; false when malformed.
bool splitListen(const std::string& listen, std::string& host, int& port) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= listen.size()) return false;
  host = listen.substr(0, colon);
  if (host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  const std::string portText = listen.substr(colon + 1);
  if (portText.size() > 5 || portText.find_first_not_of("0123456789") != std::string::npos)
    return false;
  port = std::stoi(portText);
  return port <= 65535 && !host.empty();
}

// What a self-made certificate names: the listen address when it is one address, loopback,
// and the box's host name, so that `curl --cacert` and browsers match it by name; armcap-hub
// pins the certificate and ignores names.
std::vector<std::string> certificateNames(const std::string& listenHost) {
  std::vector<std::string> candidates;
  char hostName[256] = {};
  if (::gethostname(hostName, sizeof hostName - 1) == 0 && hostName[0] != '\0')
    candidates.emplace_back(hostName);
  if (listenHost != "0.0.0.0" && listenHost != "::") candidates.push_back(listenHost);
  for (const char* loopback : {"localhost", "127.0.0.1", "::1"}) candidates.emplace_back(loopback);
  std::vector<std::string> names;  // the first is the certificate's common name
  for (const std::string& name : candidates)
    if (!name.empty() && std::find(names.begin(), names.end(), name) == names.end())
      names.push_back(name);
  return names;
}

std::string readWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The numeric address of a peer: the unit the per-address connection limit counts.
std::string addressText(const sockaddr_storage& address) {
  char text[INET6_ADDRSTRLEN] = "?";
  if (address.ss_family == AF_INET)
    ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in&>(address).sin_addr, text,
                sizeof text);
  else if (address.ss_family == AF_INET6)
    ::inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6&>(address).sin6_addr, text,
                sizeof text);
  return text;
}

using Handler = std::function<void(const Request&, Response&)>;

struct Route {
  std::string method;
  std::regex pattern;
  Handler handler;
};

// Where a connection's current request is: its clock runs from the connection's start, or
// from the end of its previous request, until the whole request is in.
enum class Phase { AwaitingRequest, Answering };

// One accepted connection, counted against the limits until libmicrohttpd closes it.
struct Peer {
  int fd = -1;  // -1 once closed (the number may belong to a newer connection)
  std::string address;
  Clock::time_point requestStart;
  Phase phase = Phase::AwaitingRequest;
  bool shutDown = false;  // closed by armcapd (deadline or evicted): no longer counted
  bool answeredBefore = false;  // a keep-alive connection between requests
};

// What the request handler gathered for one request (libmicrohttpd's per-request pointer).
struct Exchange {
  Request request;
  Peer* peer = nullptr;
  bool dispatched = false;  // handed to a worker; its connection is suspended until it is done
  Response response;
};

// Header fields of a request as the first handler call sees them.
struct HeaderScan {
  size_t count = 0;
  bool nul = false;
  bool hasAuthorization = false;
  std::string authorization;
  bool hasContentLength = false;
  std::string contentLength;
  bool chunked = false;  // Transfer-Encoding present
  const char* previousValueEnd = nullptr;
};

// libmicrohttpd parses the head in place and ends each value at the first NUL, so a NUL sent
// inside a field ("Bearer TOKEN\0junk") would silently cut it short. In its buffer a value
// is followed by its zeroed line end (CR LF or LF) and then the next field's name; anything
// else between them is what came after a NUL. The last field is followed by the zeroed empty
// line.
bool valueEndsItsLine(const char* valueEnd, const char* nextKey) {
  if (valueEnd[0] != '\0') return false;
  if (nextKey == nullptr) return valueEnd[1] == '\0';
  return nextKey == valueEnd + 1 || (valueEnd[1] == '\0' && nextKey == valueEnd + 2);
}

enum MHD_Result scanHeader(void* cls, enum MHD_ValueKind, const char* key, size_t keySize,
                           const char* value, size_t valueSize) {
  auto& scan = *static_cast<HeaderScan*>(cls);
  ++scan.count;
  const std::string name(key, keySize);
  if (scan.previousValueEnd && !valueEndsItsLine(scan.previousValueEnd, key)) scan.nul = true;
  scan.previousValueEnd = value ? value + valueSize : nullptr;
  auto is = [&](const char* wanted) {
    return name.size() == std::strlen(wanted) &&
           std::equal(name.begin(), name.end(), wanted, [](char a, char b) {
             return std::tolower(static_cast<unsigned char>(a)) == b;
           });
  };
  if (is("authorization")) {
    scan.hasAuthorization = true;
    scan.authorization.assign(value ? value : "", value ? valueSize : 0);
  } else if (is("content-length")) {
    scan.hasContentLength = true;
    scan.contentLength.assign(value ? value : "", value ? valueSize : 0);
  } else if (is("transfer-encoding")) {
    scan.chunked = true;
  }
  return MHD_YES;
}

enum MHD_Result collectParam(void* cls, enum MHD_ValueKind, const char* key, size_t keySize,
                             const char* value, size_t valueSize) {
  auto& params = *static_cast<std::vector<std::pair<std::string, std::string>>*>(cls);
  params.emplace_back(std::string(key, keySize), value ? std::string(value, valueSize) : "");
  return MHD_YES;
}

// A fixed worker pool for whole requests.
class WorkerPool {
 public:
  void start(int threads) {
    stopping_ = false;
    for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { run(); });
  }
  void post(std::function<void()> job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    changed_.notify_one();
  }
  // Runs every job already posted, then joins.
  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    changed_.notify_all();
    for (std::thread& t : threads_) t.join();
    threads_.clear();
  }

 private:
  void run() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
        if (jobs_.empty()) return;
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();
    }
  }

  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> threads_;
  bool stopping_ = false;
};

}  // namespace

struct ApiServer::Impl {
  ApiSettings settings;
  ApiBackend& backend;
  mutable std::mutex tokenMutex;  // reloadToken() replaces it while workers compare
  std::string token;              // "" refuses every request
  bool useTls = false;
  std::string tlsCertPem, tlsKeyPem;  // kept: libmicrohttpd reads them at start
  MHD_Daemon* mhd = nullptr;
  int listenFd = -1;
  int wakeFds[2] = {-1, -1};  // stop() writes to [1] to end the accept loop
  std::thread acceptor;
  WorkerPool workers;
  int boundPort = 0;
  std::shared_ptr<WaitHub> hub = std::make_shared<WaitHub>();
  std::vector<Route> routes;

  std::mutex peersMutex;
  std::list<Peer> peers;

  std::mutex countersMutex;
  api::HttpCounters counters;

  // Read-only use of the database: a few connections of the API's own (never the loop's),
  // each used by one worker at a time. WAL lets them read while capture commits.
  std::mutex poolMutex;
  std::vector<std::unique_ptr<Storage>> pool;

  Impl(ApiSettings s, ApiBackend& b) : settings(std::move(s)), backend(b) {}

  std::string tokenFile() const {
    return settings.tokenFile.empty() ? settings.stateDir + "/api.token" : settings.tokenFile;
  }

  std::string databasePath() const {
    return settings.databasePath.empty() ? settings.stateDir + "/armcap.db" : settings.databasePath;
  }

  template <typename Fn>
  auto withStorage(Fn&& fn) {
    std::unique_ptr<Storage> storage;
    {
      std::lock_guard<std::mutex> lock(poolMutex);
      if (!pool.empty()) {
        storage = std::move(pool.back());
        pool.pop_back();
      }
    }
    if (!storage) storage = std::make_unique<Storage>(databasePath());
    auto result = fn(*storage);  // a StorageError drops the connection: reopened next time
    std::lock_guard<std::mutex> lock(poolMutex);
    pool.push_back(std::move(storage));
    return result;
  }

  // Posts a command through send and waits for its reply (or the timeout, or stop()).
  CommandReply command(const std::function<void(CommandReplyFn)>& send) {
    auto pending = std::make_shared<PendingReply>();
    std::shared_ptr<WaitHub> waitHub = hub;
    send([waitHub, pending](const CommandReply& reply) {
      std::lock_guard<std::mutex> lock(waitHub->mutex);
      pending->reply = reply;
      pending->done = true;
      waitHub->changed.notify_all();
    });
    std::unique_lock<std::mutex> lock(waitHub->mutex);
    const bool answered =
        waitHub->changed.wait_for(lock, std::chrono::duration<double>(settings.commandTimeout_s),
                                  [&] { return pending->done || waitHub->stopping; });
    if (answered && pending->done) return pending->reply;
    CommandReply timedOut;
    timedOut.outcome = CommandOutcome::Unavailable;
    timedOut.reason = waitHub->stopping ? "armcapd is stopping"
                                        : "armcapd did not answer within " +
                                              std::to_string(settings.commandTimeout_s) + " s";
    return timedOut;
  }

  // Maps a command's outcome onto the endpoint's success status or the error codes.
  static void answerCommand(Response& res, const CommandReply& reply, int okStatus,
                            const char* what) {
    switch (reply.outcome) {
      case CommandOutcome::Accepted:
        res.status = okStatus;
        if (okStatus != 204)
          res.setContent(json{{"session_id", reply.sessionId}, {"result", what}}.dump(), kJson);
        return;
      case CommandOutcome::NotFound:
        return sendError(res, 404, "not found", reply.reason);
      case CommandOutcome::Conflict:
        return sendError(res, 409, "conflict", reply.reason);
      case CommandOutcome::Unavailable:
        return sendError(res, 503, "unavailable", reply.reason);
      case CommandOutcome::Failed:
        return sendError(res, 500, "internal error", reply.reason);
    }
  }

  // The command bodies: empty, or a JSON object (no fields are defined yet; any is refused
  // so that a client's typo does not pass silently).
  static bool checkCommandBody(const Request& req, Response& res) {
    if (req.body.empty()) return true;
    const json body = json::parse(req.body, nullptr, false);
    if (body.is_discarded()) {
      sendError(res, 400, "bad JSON", "the request body is not valid JSON");
      return false;
    }
    if (!body.is_object()) {
      sendError(res, 400, "bad request", "the request body must be a JSON object");
      return false;
    }
    if (!body.empty()) {
      sendError(res, 400, "bad request", "unknown field \"" + body.begin().key() + "\"");
      return false;
    }
    return true;
  }

  static bool sessionIdOf(const Request& req, Response& res, int64_t& id) {
    if (api::parseSessionId(req.matches[1], id)) return true;
    sendError(res, 404, "not found", "no session " + std::string(req.matches[1]));
    return false;
  }

  void route(const std::string& method, const std::string& pattern, Handler handler) {
    routes.push_back({method, std::regex(pattern), std::move(handler)});
  }

  // RFC 7235 2.1: credentials = auth-scheme 1*SP token68, the scheme name case-insensitive
  // ("bearer x" and "BEARER  x" are "Bearer x"). Only the scheme is parsed leniently: the
  // token itself is compared whole and in constant time.
  bool authorized(const std::string& header) const {
    const std::string scheme = "bearer";
    if (header.size() <= scheme.size() || header[scheme.size()] != ' ') return false;
    for (size_t i = 0; i < scheme.size(); ++i)
      if (std::tolower(static_cast<unsigned char>(header[i])) != scheme[i]) return false;
    const size_t tokenStart = header.find_first_not_of(' ', scheme.size());
    if (tokenStart == std::string::npos) return false;
    std::string expected;
    {
      std::lock_guard<std::mutex> lock(tokenMutex);
      expected = token;
    }
    return !expected.empty() && constantTimeEquals(header.substr(tokenStart), expected);
  }

  static bool isPublic(const std::string& path) {
    if (path == "/healthz" || path == "/") return true;
    // The dashboard's static files hold no data; everything it shows comes from the API
    // with the token the user entered.
    for (size_t i = 0; i < api::kDashboardAssetCount; ++i)
      if (path == api::kDashboardAssets[i].path) return true;
    return false;
  }

  void installRoutes();
  void serveAsset(Response& res, const std::string& path);
  void dispatch(Request& req, Response& res);
  std::optional<Response> refusal(MHD_Connection* connection, const std::string& path);

  // libmicrohttpd's callbacks and the accept loop.
  enum MHD_Result onRequest(MHD_Connection* connection, const char* url, const char* method,
                            const char* uploadData, size_t* uploadSize, void** context);
  enum MHD_Result queue(MHD_Connection* connection, const Response& res);
  void onConnection(MHD_Connection* connection, void** socketContext,
                    enum MHD_ConnectionNotificationCode code);
  void onCompleted(void** context);
  void acceptLoop();
  void acceptOne(int fd, const sockaddr_storage& address, socklen_t length);
  void closeOverdue();
  void bindListenSocket(const std::string& host, int port);
  void startMhd();
};

void ApiServer::Impl::serveAsset(Response& res, const std::string& path) {
  for (size_t i = 0; i < api::kDashboardAssetCount; ++i) {
    const api::DashboardAsset& asset = api::kDashboardAssets[i];
    if (path == asset.path) {
      res.setContent(std::string(asset.data, asset.size), asset.contentType);
      res.headers.emplace_back("Cache-Control", "no-cache");
      res.headers.emplace_back("Content-Security-Policy",
                               "default-src 'self'; img-src 'self' blob: data:; style-src 'self'");
      return;
    }
  }
  sendError(res, 404, "not found", path);
}

void ApiServer::Impl::installRoutes() {
  route("GET", "/healthz",
        [](const Request&, Response& res) { res.setContent("{\"status\":\"ok\"}", kJson); });
  route("GET", "/", [this](const Request&, Response& res) { serveAsset(res, "/index.html"); });
  for (size_t i = 0; i < api::kDashboardAssetCount; ++i) {
    const std::string path = api::kDashboardAssets[i].path;
    route("GET", std::regex_replace(path, std::regex(R"(\.)"), R"(\.)"),
          [this, path](const Request&, Response& res) { serveAsset(res, path); });
  }

  route("GET", "/metrics", [this](const Request&, Response& res) {
    const StatusSnapshot status = backend.status();
    api::HttpCounters http;
    {
      std::lock_guard<std::mutex> lock(countersMutex);
      http = counters;
    }
    std::string text;
    try {
      text = withStorage([&](Storage& s) { return api::metricsText(status, &s, http); });
    } catch (const StorageError&) {
      // Monitoring needs armcap_storage_ok most when the database is refused or failing:
      // the status and HTTP metrics still answer, without the per-session ones.
      text = api::metricsText(status, nullptr, http);
    }
    res.setContent(text, "text/plain; version=0.0.4; charset=utf-8");
  });

  route("GET", "/api/v1/status", [this](const Request&, Response& res) {
    res.setContent(api::statusJson(backend.status()), kJson);
  });

  route("POST", "/api/v1/sessions/start", [this](const Request& req, Response& res) {
    if (!checkCommandBody(req, res)) return;
    answerCommand(res, command([this](CommandReplyFn r) { backend.startSession(std::move(r)); }),
                  201, "recording");
  });
  route("POST", "/api/v1/sessions/stop", [this](const Request& req, Response& res) {
    if (!checkCommandBody(req, res)) return;
    answerCommand(res, command([this](CommandReplyFn r) { backend.stopSession(std::move(r)); }),
                  200, "stopped");
  });

  route("POST", "/api/v1/calibration", [this](const Request& req, Response& res) {
    if (!checkCommandBody(req, res)) return;
    answerCommand(res, command([this](CommandReplyFn r) { backend.startCalibration(std::move(r)); }),
                  202, "calibrating");
  });
  route("GET", "/api/v1/calibration", [this](const Request&, Response& res) {
    const auto mounting = backend.calibration();
    if (!mounting) return sendError(res, 404, "not found", api::kNoCalibration);
    res.setContent(*mounting, kJson);
  });

  route("GET", "/api/v1/sessions", [this](const Request& req, Response& res) {
    double since_s = 0;
    int limit = 100;
    std::optional<int64_t> changedAfter;
    bool since = false;
    for (const auto& [key, value] : req.params) {
      if (key == "changed_after") {
        int64_t cursor = 0;
        if (value != "0" && !api::parseSessionId(value, cursor))
          return sendError(res, 400, "bad parameter",
                           "changed_after: expected a change number (0 or more), got \"" +
                               value + "\"");
        changedAfter = cursor;
      } else if (key == "since") {
        since = true;
        if (!parseIso8601(value, since_s))
          return sendError(
              res, 400, "bad parameter",
              "since: expected ISO 8601 such as 2026-12-12T07:00:00Z, got \"" + value + "\"");
      } else if (key == "limit") {
        if (!api::parseLimit(value, limit))
          return sendError(res, 400, "bad parameter",
                           "limit: expected an integer 1..1000, got \"" + value + "\"");
      } else {
        return sendError(res, 400, "bad parameter", "unknown parameter \"" + key + "\"");
      }
    }
    if (changedAfter && since)
      return sendError(res, 400, "bad parameter", "since and changed_after exclude each other");
    res.setContent(withStorage([&](Storage& s) {
                     return changedAfter ? api::changedSessionsJson(s, *changedAfter, limit)
                                         : api::sessionsJson(s, since_s, limit);
                   }),
                   kJson);
  });

  route("GET", R"(/api/v1/sessions/([0-9]+)/samples)", [this](const Request& req, Response& res) {
    int64_t id = 0;
    if (!sessionIdOf(req, res, id)) return;
    int64_t afterFrame = std::numeric_limits<int64_t>::min();
    int limit = api::kSamplesPageDefault;
    for (const auto& [key, value] : req.params) {
      int64_t number = 0;
      if (key == "after_frame") {
        if (value != "0" && !api::parseSessionId(value, number))
          return sendError(res, 400, "bad parameter",
                           "after_frame: expected a frame number (0 or more), got \"" + value + "\"");
        afterFrame = number;
      } else if (key == "limit") {
        if (!api::parseSessionId(value, number) || number > api::kSamplesPageMax)
          return sendError(res, 400, "bad parameter",
                           "limit: expected an integer 1.." + std::to_string(api::kSamplesPageMax) +
                               ", got \"" + value + "\"");
        limit = static_cast<int>(number);
      } else {
        return sendError(res, 400, "bad parameter", "unknown parameter \"" + key + "\"");
      }
    }
    bool removed = false;
    const auto samples = withStorage([&](Storage& s) {
      const auto session = s.session(id);
      removed = session && session->samplesRemoved;
      return removed ? std::nullopt : api::sessionSamplesJson(s, id, afterFrame, limit);
    });
    if (removed)
      return sendError(res, 410, "gone",
                       "session " + std::to_string(id) + ": its samples were removed after the "
                       "clinic hub confirmed it holds them ([storage] retention_days)");
    if (!samples) return sendError(res, 404, "not found", "no session " + std::to_string(id));
    res.setContent(*samples, kJson);
  });

  route("GET", R"(/api/v1/sessions/([0-9]+))", [this](const Request& req, Response& res) {
    int64_t id = 0;
    if (!sessionIdOf(req, res, id)) return;
    const auto detail = withStorage([&](Storage& s) { return api::sessionDetailJson(s, id); });
    if (!detail) return sendError(res, 404, "not found", "no session " + std::to_string(id));
    res.setContent(*detail, kJson);
  });

  route("GET", R"(/api/v1/sessions/([0-9]+)/metrics)", [this](const Request& req, Response& res) {
    int64_t id = 0;
    if (!sessionIdOf(req, res, id)) return;
    std::string missing;
    const auto metrics =
        withStorage([&](Storage& s) { return api::sessionMetricsJson(s, id, missing); });
    if (!metrics) return sendError(res, 404, "not found", missing);
    res.setContent(*metrics, kJson);
  });

  route("GET", "/api/v1/progress", [this](const Request& req, Response& res) {
    double since_s = 0;
    double until_s = api::nowUnixSeconds() + 1.0;
    for (const auto& [key, value] : req.params) {
      double* target = key == "since" ? &since_s : key == "until" ? &until_s : nullptr;
      if (!target) return sendError(res, 400, "bad parameter", "unknown parameter \"" + key + "\"");
      if (!parseIso8601(value, *target))
        return sendError(res, 400, "bad parameter",
                         key + ": expected ISO 8601 such as 2026-12-12T07:00:00Z, got \"" + value +
                             "\"");
    }
    if (!(since_s < until_s))
      return sendError(res, 400, "bad parameter", "since must be before until");
    res.setContent(withStorage([&](Storage& s) { return api::progressJson(s, since_s, until_s); }),
                   kJson);
  });

  // Files answer whole: Range is ignored (RFC 9110 14.2 lets a server do so), which bounds
  // every answer by the file's own size.
  route("GET",
        R"(/api/v1/sessions/([0-9]+)/(angles\.csv|angles\.mot|markers\.trc|report\.json|metrics\.json))",
        [this](const Request& req, Response& res) {
          int64_t id = 0;
          if (!sessionIdOf(req, res, id)) return;
          const std::string name = req.matches[2];
          const auto found = withStorage([&](Storage& s) {
            std::pair<std::optional<SessionInfo>, std::optional<std::string>> out;
            out.first = s.session(id);
            if (out.first) out.second = s.resultFile(id, name);
            return out;
          });
          if (!found.first)
            return sendError(res, 404, "not found", "no session " + std::to_string(id));
          if (!found.second && found.first->samplesRemoved)
            return sendError(res, 410, "gone",
                             "session " + std::to_string(id) + ": its files were removed after "
                             "the clinic hub confirmed it holds the session ([storage] retention_days)");
          if (!found.second)
            return sendError(res, 404, "not found",
                             "session " + std::to_string(id) + " is " +
                                 sessionStateName(found.first->state) + " and has no " + name);
          res.setContent(*found.second, fileContentType(name));
          res.headers.emplace_back("Content-Disposition", "attachment; filename=\"session-" +
                                                              std::to_string(id) + "-" + name +
                                                              "\"");
        });

  // The clinic hub's word that it holds sessions (daemon/daemon.md "Retention").
  route("POST", "/api/v1/sessions/acknowledge", [this](const Request& req, Response& res) {
    const json body = json::parse(req.body, nullptr, false);
    const char* expected = "expected {\"sessions\": [{\"uid\": \"UUID\", \"samples\": N}, ...]}";
    if (body.is_discarded() || !body.is_object() || body.size() != 1 || !body.contains("sessions") ||
        !body["sessions"].is_array() || body["sessions"].empty())
      return sendError(res, 400, "bad request", expected);
    std::vector<std::pair<std::string, int64_t>> held;
    for (const json& entry : body["sessions"]) {
      if (!entry.is_object() || entry.size() != 2 || !entry.contains("uid") || !entry["uid"].is_string() ||
          !entry.contains("samples") || !entry["samples"].is_number_integer() ||
          entry["samples"].get<int64_t>() < 0)
        return sendError(res, 400, "bad request", expected);
      held.emplace_back(entry["uid"].get<std::string>(), entry["samples"].get<int64_t>());
    }
    const double now = api::nowUnixSeconds();
    json recorded = json::array(), refused = json::array();
    withStorage([&](Storage& s) {
      for (const auto& [uid, samples] : held) {
        const HeldAcknowledgement outcome = s.acknowledgeHeld(uid, samples, now);
        if (outcome == HeldAcknowledgement::Recorded)
          recorded.push_back(uid);
        else
          refused.push_back({{"uid", uid}, {"reason", heldAcknowledgementText(outcome)}});
      }
      return 0;
    });
    if (!recorded.empty()) backend.sessionsAcknowledged();
    res.setContent(json{{"acknowledged", recorded}, {"refused", refused}}.dump(), kJson);
  });

  route("POST", R"(/api/v1/sessions/([0-9]+)/process)", [this](const Request& req, Response& res) {
    int64_t id = 0;
    if (!sessionIdOf(req, res, id) || !checkCommandBody(req, res)) return;
    answerCommand(res,
                  command([&](CommandReplyFn r) { backend.processSession(id, std::move(r)); }),
                  202, "queued");
  });

  route("DELETE", R"(/api/v1/sessions/([0-9]+))", [this](const Request& req, Response& res) {
    int64_t id = 0;
    if (!sessionIdOf(req, res, id)) return;
    answerCommand(res, command([&](CommandReplyFn r) { backend.deleteSession(id, std::move(r)); }),
                  204, "deleted");
  });
}

// Runs the route of a whole, authorised request on a worker; unknown routes 404, known ones
// with another method 405 (with Allow); every error has a JSON body.
void ApiServer::Impl::dispatch(Request& req, Response& res) {
  const std::string method = req.method == "HEAD" ? "GET" : req.method;
  std::string allowed;
  for (const Route& r : routes) {
    std::smatch matches;
    if (!std::regex_match(req.path, matches, r.pattern)) continue;
    if (r.method != method) {
      if (allowed.find(r.method) == std::string::npos)
        allowed += (allowed.empty() ? "" : ", ") + r.method;
      continue;
    }
    req.matches = std::move(matches);
    try {
      r.handler(req, res);
    } catch (const StorageError& e) {
      res = Response();
      sendError(res, 503, "storage", e.what());
    } catch (const std::exception& e) {
      logError("api: %s %s: %s", req.method.c_str(), req.path.c_str(), e.what());
      res = Response();
      sendError(res, 500, "internal error", e.what());
    }
    return;
  }
  if (!allowed.empty()) {
    res.headers.emplace_back("Allow", allowed);
    return sendError(res, 405, "method not allowed", req.method + " " + req.path);
  }
  sendError(res, 404, "not found", req.path);
}

// The checks of a request's first handler call, on its head alone: the answer when it is
// refused.
std::optional<Response> ApiServer::Impl::refusal(MHD_Connection* connection,
                                                 const std::string& path) {
  HeaderScan scan;
  MHD_get_connection_values_n(connection, MHD_HEADER_KIND, scanHeader, &scan);
  if (scan.previousValueEnd && !valueEndsItsLine(scan.previousValueEnd, nullptr)) scan.nul = true;
  const MHD_ConnectionInfo* size =
      MHD_get_connection_info(connection, MHD_CONNECTION_INFO_REQUEST_HEADER_SIZE);
  Response res;
  res.close = true;  // the head itself is suspect: nothing more is read from this stream
  if (scan.count > settings.maxHeaderCount ||
      (size && size->header_size > settings.maxHeaderBytes)) {
    sendError(res, 431, "request header fields too large",
              "at most " + std::to_string(settings.maxHeaderCount) + " header fields and " +
                  std::to_string(settings.maxHeaderBytes) + " bytes of request head");
    return res;
  }
  if (scan.nul) {
    sendError(res, 400, "bad request", "a NUL byte in a header field");
    return res;
  }
  const bool digitsOnly = !scan.contentLength.empty() && scan.contentLength.size() <= 18 &&
                          scan.contentLength.find_first_not_of("0123456789") == std::string::npos;
  if (scan.hasContentLength && !digitsOnly) {
    sendError(res, 400, "bad request",
              "Content-Length: expected a decimal number, got \"" + scan.contentLength + "\"");
    return res;
  }
  // A refusal leaves the body unread: the connection closes after it when one follows.
  const uint64_t declared = scan.hasContentLength ? std::stoull(scan.contentLength) : 0;
  res.close = scan.chunked || declared > 0;
  if (!isPublic(path) && !authorized(scan.authorization)) {
    {
      std::lock_guard<std::mutex> lock(countersMutex);
      ++counters.unauthorized;
    }
    res.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"armcapd\"");
    sendError(res, 401, "unauthorized", scan.hasAuthorization ? "wrong token" : "missing bearer token");
    return res;
  }
  if (declared > settings.maxBody_bytes) {
    sendError(res, 413, "payload too large",
              "request bodies are limited to " + std::to_string(settings.maxBody_bytes) +
                  " bytes");
    return res;
  }
  return std::nullopt;
}

enum MHD_Result ApiServer::Impl::queue(MHD_Connection* connection, const Response& res) {
  MHD_Response* response = MHD_create_response_from_buffer(
      res.body.size(), const_cast<char*>(res.body.data()), MHD_RESPMEM_MUST_COPY);
  if (!response) return MHD_NO;
  if (!res.contentType.empty())
    MHD_add_response_header(response, "Content-Type", res.contentType.c_str());
  for (const auto& [name, value] : res.headers)
    MHD_add_response_header(response, name.c_str(), value.c_str());
  if (res.close) MHD_add_response_header(response, "Connection", "close");
  {
    std::lock_guard<std::mutex> lock(countersMutex);
    ++counters.requestsByStatus[res.status];
  }
  const enum MHD_Result queued =
      MHD_queue_response(connection, static_cast<unsigned int>(res.status), response);
  MHD_destroy_response(response);
  return queued;
}

enum MHD_Result ApiServer::Impl::onRequest(MHD_Connection* connection, const char* url,
                                           const char* method, const char* uploadData,
                                           size_t* uploadSize, void** context) {
  auto* exchange = static_cast<Exchange*>(*context);
  if (!exchange) {  // the head is in; no byte of the body is read yet
    exchange = new Exchange;  // freed by onCompleted
    *context = exchange;
    exchange->request.method = method;
    exchange->request.path = url;
    const MHD_ConnectionInfo* info =
        MHD_get_connection_info(connection, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    exchange->peer = info ? static_cast<Peer*>(info->socket_context) : nullptr;
    if (auto refused = refusal(connection, exchange->request.path)) return queue(connection, *refused);
    MHD_get_connection_values_n(connection, MHD_GET_ARGUMENT_KIND, collectParam,
                                &exchange->request.params);
    return MHD_YES;
  }
  if (*uploadSize != 0) {
    // Only a chunked body can grow past the limit (a declared length was checked): it is
    // refused as it does, the connection closed without reading on.
    if (exchange->request.body.size() + *uploadSize > settings.maxBody_bytes) return MHD_NO;
    exchange->request.body.append(uploadData, *uploadSize);
    *uploadSize = 0;
    return MHD_YES;
  }
  if (!exchange->dispatched) {  // the whole request is in: a worker answers it
    if (exchange->peer) {
      std::lock_guard<std::mutex> lock(peersMutex);
      exchange->peer->phase = Phase::Answering;
    }
    exchange->dispatched = true;
    MHD_suspend_connection(connection);
    workers.post([this, connection, exchange] {
      dispatch(exchange->request, exchange->response);
      MHD_resume_connection(connection);
    });
    return MHD_YES;
  }
  return queue(connection, exchange->response);  // resumed with the worker's answer
}

void ApiServer::Impl::onCompleted(void** context) {
  auto* exchange = static_cast<Exchange*>(*context);
  if (!exchange) return;
  if (exchange->peer) {  // the next request on this connection starts its clock now
    std::lock_guard<std::mutex> lock(peersMutex);
    exchange->peer->phase = Phase::AwaitingRequest;
    exchange->peer->requestStart = Clock::now();
    exchange->peer->answeredBefore = true;
  }
  delete exchange;
  *context = nullptr;
}

// A connection's context is the Peer the accept loop listed for its socket, until it closes.
void ApiServer::Impl::onConnection(MHD_Connection* connection, void** socketContext,
                                   enum MHD_ConnectionNotificationCode code) {
  std::lock_guard<std::mutex> lock(peersMutex);
  if (code == MHD_CONNECTION_NOTIFY_STARTED) {
    const MHD_ConnectionInfo* info =
        MHD_get_connection_info(connection, MHD_CONNECTION_INFO_CONNECTION_FD);
    for (Peer& peer : peers)
      if (info && peer.fd == info->connect_fd) *socketContext = &peer;
    return;
  }
  Peer* peer = static_cast<Peer*>(*socketContext);
  peers.remove_if([peer](const Peer& p) { return &p == peer; });
  *socketContext = nullptr;
}

// Closes connections whose request has not arrived whole in time. shutdown() (not close()):
// libmicrohttpd sees the end of the stream and closes the connection itself.
void ApiServer::Impl::closeOverdue() {
  const auto now = Clock::now();
  const auto limit = std::chrono::duration<double>(settings.requestTimeout_s);
  std::lock_guard<std::mutex> lock(peersMutex);
  for (Peer& peer : peers)
    if (!peer.shutDown && peer.fd >= 0 && peer.phase == Phase::AwaitingRequest &&
        now - peer.requestStart > limit) {
      ::shutdown(peer.fd, SHUT_RDWR);
      peer.shutDown = true;
    }
}

void ApiServer::Impl::acceptOne(int fd, const sockaddr_storage& address, socklen_t length) {
  const int yes = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);  // 26 ms per request without
  const std::string from = addressText(address);
  const auto now = Clock::now();
  std::unique_lock<std::mutex> lock(peersMutex);
  size_t total = 0, fromThere = 0;
  // Who makes room: a connection that never sent a whole request before one that was
  // answered and idles between requests (a kept-alive dashboard), the longest waiting first.
  auto before = [](const Peer* a, const Peer* b) {
    if (!b) return true;
    if (a->answeredBefore != b->answeredBefore) return !a->answeredBefore;
    return a->requestStart < b->requestStart;
  };
  Peer* oldestWaiting = nullptr;      // of all, when the total is at its limit
  Peer* oldestWaitingThere = nullptr;  // of this address, when its share is
  for (Peer& peer : peers) {
    if (peer.fd == fd) peer.fd = -1;  // closed: its number is this new connection's
    if (peer.shutDown || peer.fd < 0) continue;
    ++total;
    const bool sameAddress = peer.address == from;
    if (sameAddress) ++fromThere;
    if (peer.phase != Phase::AwaitingRequest ||
        now - peer.requestStart < std::chrono::duration<double>(kEvictableAfter_s))
      continue;
    if (before(&peer, oldestWaiting)) oldestWaiting = &peer;
    if (sameAddress && before(&peer, oldestWaitingThere)) oldestWaitingThere = &peer;
  }
  Peer* evict = nullptr;
  bool refuse = false;
  if (fromThere >= static_cast<size_t>(settings.maxConnectionsPerAddress)) {
    evict = oldestWaitingThere;
    refuse = !evict;
  } else if (total >= static_cast<size_t>(settings.maxConnections)) {
    evict = oldestWaiting;
    refuse = !evict;
  }
  if (evict) {
    ::shutdown(evict->fd, SHUT_RDWR);
    evict->shutDown = true;
  }
  if (refuse) {
    lock.unlock();
    if (!useTls) {  // over TLS a plain answer would be noise: the close says it
      const std::string body =
          api::errorJson("unavailable", "too many connections; try again in a moment");
      const std::string answer = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: " +
                                 std::string(kJson) + "\r\nContent-Length: " +
                                 std::to_string(body.size()) +
                                 "\r\nRetry-After: 1\r\nConnection: close\r\n\r\n" + body;
      (void)::send(fd, answer.data(), answer.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::shutdown(fd, SHUT_WR);
    }
    ::close(fd);
    std::lock_guard<std::mutex> counted(countersMutex);
    ++counters.requestsByStatus[503];
    return;
  }
  peers.push_back(Peer{fd, from, now, Phase::AwaitingRequest, false, false});
  Peer* peer = &peers.back();
  lock.unlock();
  // libmicrohttpd owns (and closes) the socket from here, also when it cannot take it.
  if (MHD_add_connection(mhd, fd, reinterpret_cast<const sockaddr*>(&address), length) != MHD_YES) {
    std::lock_guard<std::mutex> relock(peersMutex);
    peers.remove_if([peer](const Peer& p) { return &p == peer; });
  }
}

void ApiServer::Impl::acceptLoop() {
  pollfd fds[2] = {{listenFd, POLLIN, 0}, {wakeFds[0], POLLIN, 0}};
  for (;;) {
    const int ready = ::poll(fds, 2, 200);  // 200 ms: the deadline sweep's resolution
    if (fds[1].revents) return;
    if (ready > 0 && (fds[0].revents & POLLIN)) {
      for (;;) {
        sockaddr_storage address{};
        socklen_t length = sizeof address;
        const int fd = ::accept4(listenFd, reinterpret_cast<sockaddr*>(&address), &length,
                                 SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) break;  // EAGAIN, or a connection reset before it was accepted
        acceptOne(fd, address, length);
      }
    }
    closeOverdue();
  }
}

void ApiServer::Impl::bindListenSocket(const std::string& host, int port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string portText = std::to_string(port);
  if (::getaddrinfo(host.c_str(), portText.c_str(), &hints, &found) != 0 || !found)
    throw ApiError("[api] listen " + settings.listen +
                   ": cannot bind: the address does not resolve");
  int bindErrno = 0;
  for (addrinfo* a = found; a && listenFd < 0; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) {
      bindErrno = errno;
      continue;
    }
    // SO_REUSEADDR only: SO_REUSEPORT would let a second process bind the same port and take
    // a share of the clinicians' connections (and their tokens).
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, 128) == 0) {
      listenFd = fd;
    } else {
      bindErrno = errno;
      ::close(fd);
    }
  }
  ::freeaddrinfo(found);
  if (listenFd < 0)
    throw ApiError("[api] listen " + settings.listen + ": cannot bind: " +
                   std::strerror(bindErrno));
  sockaddr_storage bound{};
  socklen_t length = sizeof bound;
  ::getsockname(listenFd, reinterpret_cast<sockaddr*>(&bound), &length);
  boundPort = ntohs(bound.ss_family == AF_INET6
                        ? reinterpret_cast<sockaddr_in6&>(bound).sin6_port
                        : reinterpret_cast<sockaddr_in&>(bound).sin_port);
}

void ApiServer::Impl::startMhd() {
  const MHD_AccessHandlerCallback request = [](void* cls, MHD_Connection* connection,
                                               const char* url, const char* method, const char*,
                                               const char* uploadData, size_t* uploadSize,
                                               void** context) {
    return static_cast<Impl*>(cls)->onRequest(connection, url, method, uploadData, uploadSize,
                                              context);
  };
  const MHD_RequestCompletedCallback completed = [](void* cls, MHD_Connection*, void** context,
                                                    enum MHD_RequestTerminationCode) {
    static_cast<Impl*>(cls)->onCompleted(context);
  };
  const MHD_NotifyConnectionCallback connected = [](void* cls, MHD_Connection* connection,
                                                    void** socketContext,
                                                    enum MHD_ConnectionNotificationCode code) {
    static_cast<Impl*>(cls)->onConnection(connection, socketContext, code);
  };

  const unsigned int flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL |
                             MHD_ALLOW_SUSPEND_RESUME | MHD_USE_NO_LISTEN_SOCKET |
                             (useTls ? MHD_USE_TLS : 0);
  const unsigned int idle_s =
      static_cast<unsigned int>(std::max(1.0, std::ceil(settings.readTimeout_s)));
  // libmicrohttpd's own ceiling sits above armcapd's: connections armcapd shut down still
  // count there until their close is seen.
  const unsigned int connectionCeiling = static_cast<unsigned int>(2 * settings.maxConnections);
  std::vector<MHD_OptionItem> options = {
      {MHD_OPTION_CONNECTION_MEMORY_LIMIT, static_cast<intptr_t>(kConnectionPool_bytes), nullptr},
      {MHD_OPTION_CONNECTION_LIMIT, connectionCeiling, nullptr},
      {MHD_OPTION_CONNECTION_TIMEOUT, idle_s, nullptr},
      {MHD_OPTION_STRICT_FOR_CLIENT, 1, nullptr},
      {MHD_OPTION_NOTIFY_COMPLETED, reinterpret_cast<intptr_t>(completed), this},
      {MHD_OPTION_NOTIFY_CONNECTION, reinterpret_cast<intptr_t>(connected), this},
  };
  if (useTls) {
    options.push_back({MHD_OPTION_HTTPS_MEM_CERT, 0, const_cast<char*>(tlsCertPem.c_str())});
    options.push_back({MHD_OPTION_HTTPS_MEM_KEY, 0, const_cast<char*>(tlsKeyPem.c_str())});
    options.push_back({MHD_OPTION_HTTPS_PRIORITIES, 0, const_cast<char*>(kTlsPriorities)});
  }
  options.push_back({MHD_OPTION_END, 0, nullptr});
  mhd = MHD_start_daemon(flags, 0, nullptr, nullptr, request, this, MHD_OPTION_ARRAY,
                         options.data(), MHD_OPTION_END);
  if (!mhd) {
    if (useTls)
      throw ApiError("[api] TLS: " + settings.tlsCert + " / " + settings.tlsKey +
                     ": not a matching PEM certificate and private key");
    throw ApiError("[api] listen " + settings.listen + ": the HTTP server did not start");
  }
}

ApiServer::ApiServer(ApiSettings settings, ApiBackend& backend)
    : impl_(std::make_unique<Impl>(std::move(settings), backend)) {}

ApiServer::~ApiServer() { stop(); }

void ApiServer::start() {
  Impl& d = *impl_;
  if (d.mhd) return;
  std::string host;
  int port = 0;
  if (!splitListen(d.settings.listen, host, port))
    throw ApiError("[api] listen: expected \"ADDRESS:PORT\", got \"" + d.settings.listen + "\"");

  {
    const std::string token =
        d.settings.token.empty() ? loadOrCreateApiToken(d.tokenFile()) : d.settings.token;
    std::lock_guard<std::mutex> lock(d.tokenMutex);
    d.token = token;
  }

  d.useTls = d.settings.tlsSelfSigned || !d.settings.tlsCert.empty() || !d.settings.tlsKey.empty();
  std::string tlsNote;  // the certificate and its fingerprint, for the log once it serves
  if (d.settings.tlsSelfSigned) {
    const TlsIdentity identity = loadOrCreateSelfSignedTls(d.settings.stateDir, certificateNames(host));
    d.tlsCertPem = identity.certificatePem;
    d.tlsKeyPem = identity.keyPem;
    tlsNote = identity.certificatePath + (identity.created ? " (made now)" : "") + ", fingerprint " +
              identity.fingerprint;
  } else if (d.useTls) {
    if (d.settings.tlsCert.empty() || d.settings.tlsKey.empty())
      throw ApiError("[api] tls_cert and tls_key: set both for HTTPS, or neither");
    for (const std::string& file : {d.settings.tlsCert, d.settings.tlsKey})
      if (::access(file.c_str(), R_OK) != 0) throw ApiError("[api] TLS: cannot read " + file);
    d.tlsCertPem = readWhole(d.settings.tlsCert);
    d.tlsKeyPem = readWhole(d.settings.tlsKey);
  }

  d.routes.clear();  // a start that failed before may have listed them (the daemon retries)
  d.installRoutes();
  d.startMhd();
  if (d.useTls && tlsNote.empty()) {
    try {  // libmicrohttpd took the pair: the certificate parses
      tlsNote = d.settings.tlsCert + ", fingerprint " + certificateFingerprint(d.tlsCertPem, d.settings.tlsCert);
    } catch (const ApiError& e) {
      tlsNote = e.what();
    }
  }
  try {
    d.bindListenSocket(host, port);
    if (::pipe2(d.wakeFds, O_CLOEXEC) != 0)
      throw ApiError(std::string("[api] cannot create a pipe: ") + std::strerror(errno));
  } catch (...) {
    MHD_stop_daemon(d.mhd);
    d.mhd = nullptr;
    if (d.listenFd >= 0) ::close(d.listenFd);
    d.listenFd = -1;
    throw;
  }
  {
    std::lock_guard<std::mutex> lock(d.hub->mutex);
    d.hub->stopping = false;
  }
  const int threads = d.settings.threads > 0 ? d.settings.threads : 1;
  d.workers.start(threads);
  d.acceptor = std::thread([&d] { d.acceptLoop(); });

  // STATE_DIR/api.port (written whole, then renamed): tests and scripts find a port-0 server.
  // A failed write (a full disk) is said and not renamed: an empty api.port would be worse
  // than none.
  const std::string portFile = d.settings.stateDir + "/api.port";
  bool written = false;
  {
    std::ofstream out(portFile + ".tmp");
    out << d.boundPort << "\n";
    out.flush();
    written = static_cast<bool>(out);
  }
  std::error_code ec;
  if (written)
    std::filesystem::rename(portFile + ".tmp", portFile, ec);
  else
    std::filesystem::remove(portFile + ".tmp", ec);
  if (!written || ec)
    logWarning("api: cannot write %s: %s", portFile.c_str(),
               written ? ec.message().c_str() : "write failed (disk full?)");
  if (d.useTls) logInfo("api: TLS certificate %s", tlsNote.c_str());
  logInfo("api: listening on %s (%d worker threads)", url().c_str(), threads);
}

void ApiServer::stop() {
  Impl& d = *impl_;
  {
    std::lock_guard<std::mutex> lock(d.hub->mutex);
    d.hub->stopping = true;
    d.hub->changed.notify_all();
  }
  if (!d.mhd) return;
  const char wake = 1;
  (void)::write(d.wakeFds[1], &wake, 1);
  if (d.acceptor.joinable()) d.acceptor.join();
  ::close(d.listenFd);
  // Workers finish what they hold (waits end at once: stopping), resuming their connections;
  // libmicrohttpd may only stop with none suspended.
  d.workers.stop();
  // What they answered goes out before the connections close (1 s at most: a client that
  // does not read is not waited for).
  const auto flushed = Clock::now() + std::chrono::seconds(1);
  for (bool answering = true; answering && Clock::now() < flushed;) {
    {
      std::lock_guard<std::mutex> lock(d.peersMutex);
      answering = std::any_of(d.peers.begin(), d.peers.end(), [](const Peer& p) {
        return p.phase == Phase::Answering && !p.shutDown && p.fd >= 0;
      });
    }
    if (answering) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  MHD_stop_daemon(d.mhd);
  d.mhd = nullptr;
  for (int& fd : d.wakeFds) {
    ::close(fd);
    fd = -1;
  }
  d.listenFd = -1;
  d.peers.clear();
  // A stale api.port would point scripts at a port someone else may own.
  std::error_code ec;
  std::filesystem::remove(d.settings.stateDir + "/api.port", ec);
  std::lock_guard<std::mutex> lock(d.poolMutex);
  d.pool.clear();
}

void ApiServer::reloadToken() {
  Impl& d = *impl_;
  if (!d.mhd || !d.settings.token.empty()) return;
  std::string token;
  try {
    token = loadOrCreateApiToken(d.tokenFile());
  } catch (const ApiError& e) {
    logError("api: %s; every request is refused until it is fixed (then SIGHUP)", e.what());
  }
  std::lock_guard<std::mutex> lock(d.tokenMutex);
  if (!token.empty() && token != d.token) logInfo("api: token reloaded from %s", d.tokenFile().c_str());
  d.token = token;
}

int ApiServer::port() const { return impl_->boundPort; }

bool ApiServer::tls() const {
  const ApiSettings& s = impl_->settings;
  return s.tlsSelfSigned || (!s.tlsCert.empty() && !s.tlsKey.empty());
}

std::string ApiServer::url() const {
  std::string host;
  int ignored = 0;
  splitListen(impl_->settings.listen, host, ignored);
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  return std::string(tls() ? "https://" : "http://") + host + ":" + std::to_string(port());
}

}  // namespace armcap::daemon
