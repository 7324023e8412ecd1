// armcapd's REST API and dashboard (daemon/daemon.md "REST"): the server and what it needs.
//
// No httplib or json type appears here: the server lives behind a pimpl in daemon/api.
// Handlers never touch daemon state: commands go to an ApiBackend that posts them to the
// daemon's event loop, and reads go to the database through connections of the API's own.
#pragma once

#include <armcap/daemon/appliance.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <optional>
#include <string>

namespace armcap::daemon {

/// A server that cannot start (bad listen address, port in use, unreadable TLS files,
/// token file that cannot be created): what() is one line naming what failed.
class ApiError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How a command posted to the daemon ended; the server maps it onto an HTTP status.
enum class CommandOutcome {
  Accepted,     ///< 200 / 201 / 202 / 204 by endpoint
  NotFound,     ///< 404: no such session
  Conflict,     ///< 409: does not apply now (reason says why)
  Unavailable,  ///< 503: the daemon did not answer in time, or is stopping
  Failed,       ///< 500: the daemon tried and failed (reason says what is left as it was)
};

struct CommandReply {
  CommandOutcome outcome = CommandOutcome::Accepted;
  std::string reason;     ///< why not, for the error body's "detail"
  int64_t sessionId = 0;  ///< the session started / stopped / queued / deleted
};
using CommandReplyFn = std::function<void(const CommandReply&)>;

/// The daemon as the API sees it. Implemented over Appliance by armcapd
/// (daemon/armcapd/api_backend.cpp) and by fakes in tests.
///
/// Threads: every function is called from an HTTP worker thread; the reply functions may
/// be called from any thread (the daemon's loop), once, possibly after the server gave up
/// waiting (they must stay safe to call then).
class ApiBackend {
 public:
  virtual ~ApiBackend() = default;
  /// A consistent copy of the daemon's status (never blocks on capture).
  virtual StatusSnapshot status() = 0;
  /// Same effect as the button: start / stop a session.
  virtual void startSession(CommandReplyFn reply) = 0;
  virtual void stopSession(CommandReplyFn reply) = 0;
  /// Queue a stored session now, bypassing the nightly window.
  virtual void processSession(int64_t sessionId, CommandReplyFn reply) = 0;
  /// Delete a session and all derived data (its kept images too); Conflict while it records
  /// or is processed; Failed when some of it could not be removed (the session is kept).
  virtual void deleteSession(int64_t sessionId, CommandReplyFn reply) = 0;
  /// The clinic hub confirmed it holds sessions (stored already): retention may look now.
  virtual void sessionsAcknowledged() {}
  /// Start a calibration of the camera's mounting (as a long press of the button); Conflict
  /// while recording, processing or calibrating.
  virtual void startCalibration(CommandReplyFn reply) = 0;
  /// The mounting file in use (JSON text), nullopt when the box has not been calibrated.
  virtual std::optional<std::string> calibration() = 0;
};

/// [api] of daemon/daemon.md plus the limits the server enforces.
struct ApiSettings {
  std::string listen = "127.0.0.1:8080";     ///< "ADDRESS:PORT"; port 0 picks a free port
  std::string stateDir = "/var/lib/armcap";  ///< api.port and the default api.token go here
  std::string databasePath;                  ///< armcap.db; "" = STATE_DIR/armcap.db
  std::string tokenFile;  ///< "" = STATE_DIR/api.token (created 0600 at first start)
  std::string token;      ///< non-empty: use this token instead of any file (tests)
  std::string tlsCert;    ///< PEM certificate; with tlsKey: HTTPS
  std::string tlsKey;     ///< PEM private key
  /// HTTPS with the key and certificate made in stateDir (loadOrCreateSelfSignedTls, at
  /// start); tlsCert and tlsKey empty.
  bool tlsSelfSigned = false;
  int threads = 4;  ///< workers for whole requests (the API must not compete with capture)
  size_t maxBody_bytes = 64 * 1024;  ///< larger request bodies get 413 (chunked ones too)
  size_t maxHeaderBytes = 16 * 1024;  ///< request line and header fields together: else 431
  size_t maxHeaderCount = 64;         ///< header fields: more get 431
  int maxConnections = 128;           ///< open at once; one more gets 503 (see ApiServer)
  int maxConnectionsPerAddress = 32;  ///< open at once from one client address
  double requestTimeout_s = 10.0;  ///< a request must arrive whole within this (slowloris)
  double commandTimeout_s = 5.0;   ///< wait this long for the daemon loop's answer (503)
  double readTimeout_s = 5.0;      ///< a connection silent this long (reading or writing) closes
};

/// The HTTP(S) server: routes of daemon/daemon.md, Bearer-token authentication (all but
/// /healthz), the dashboard at "/", Prometheus metrics at /metrics.
///
/// Bounds, all before the token is checked: at most maxConnections open connections and
/// maxConnectionsPerAddress from one address (one too many first closes the connection of
/// that address, or of any, that has waited longest without sending a whole request; with
/// none to close it gets 503 and is closed); a request whose head and body have not arrived
/// within requestTimeout_s of the connection's start (or of its previous answer) is closed;
/// a fixed memory pool per connection (the header block is read into it); header bounds,
/// token and declared body size are checked on the head alone (431, 400, 401, 413: then the
/// connection closes if a body follows), so "Expect: 100-continue" is answered only after.
///
/// Threads: construct, start() and stop() on one thread (the daemon's main/loop thread);
/// one thread accepts, one does all socket I/O, `threads` workers answer whole requests.
class ApiServer {
 public:
  /// backend must outlive the server.
  ApiServer(ApiSettings settings, ApiBackend& backend);
  ~ApiServer();  ///< stop()s
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;

  /// Loads or creates the token (and with tlsSelfSigned the TLS key and certificate), binds,
  /// writes STATE_DIR/api.port and starts serving; logs the certificate's fingerprint.
  /// Returns once the socket accepts connections. Throws ApiError.
  void start();
  /// Stops accepting, ends waits for the daemon (503) and joins the threads. Idempotent.
  void stop();
  /// Reads the token file again (SIGHUP): a replaced file's token replaces the old one, a
  /// deleted file gets a new token (the old one is revoked). When the file cannot be used
  /// (too open, too short, unreadable) every request is refused (401) until it can, and the
  /// reason is logged. Nothing when the server is stopped or the token was configured.
  void reloadToken();

  /// The bound port (after start; the chosen one when the configured port was 0).
  int port() const;
  bool tls() const;
  /// "http://127.0.0.1:PORT" or "https://..." (after start).
  std::string url() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The API token: loaded from path, or (file absent) 32 random bytes from getrandom() as
/// 64 hex digits written to a new 0600 file. Throws ApiError when neither works, or the
/// file holds fewer than 16 characters.
std::string loadOrCreateApiToken(const std::string& path);

/// Equality in time independent of where a and b differ (no early exit on the first
/// mismatching byte), so a network client cannot guess the token byte by byte.
bool constantTimeEquals(const std::string& a, const std::string& b);

/// "2026-12-12T07:01:02Z", "2026-12-12T07:01:02.5+01:00", "2026-12-12" (UTC midnight) as
/// Unix seconds; false for anything else (the API answers 400).
bool parseIso8601(const std::string& text, double& unix_s);

}  // namespace armcap::daemon
