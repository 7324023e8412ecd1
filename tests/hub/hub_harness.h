// Test helpers for armcap-hub: real armcapd kiosks on loopback (tests/api's ApiDaemon: sim
// camera, sim button) that record short sessions, and the real armcap-hub binary, once or as
// a daemon whose log the test reads line by line.
#pragma once

#include "../api/api_daemon.h"
#include "test_postgres.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace armcap::test {

inline const std::string kHubPath = std::string(ARMCAP_BINARY_DIR) + "/daemon/hub/armcap-hub";

/// One kiosk: armcapd with the simulated camera and button, its sessions processed at once.
class Kiosk {
 public:
  explicit Kiosk(const std::string& name) : name_(name), daemon_(std::make_unique<ApiDaemon>("hub-" + name)) {}

  const std::string& name() const { return name_; }
  ApiDaemon& daemon() { return *daemon_; }
  std::string url() const {
    return std::string(daemon_->https() ? "https" : "http") + "://127.0.0.1:" +
           std::to_string(daemon_->port());
  }
  std::string tokenFile() const { return (daemon_->stateDir() / "api.token").string(); }
  std::string databasePath() const { return (daemon_->stateDir() / "armcap.db").string(); }

  /// Starts armcapd and waits until it is idle with its camera streaming.
  bool start() { return daemon_->start() && daemon_->waitUntilIdle(); }
  /// Starts every kiosk at once, then waits for each.
  static bool startAll(const std::vector<Kiosk*>& kiosks) {
    for (Kiosk* k : kiosks)
      if (!k->daemon_->launch()) return false;
    for (Kiosk* k : kiosks)
      if (!k->daemon_->waitForApi(30) || !k->daemon_->waitUntilIdle()) return false;
    return true;
  }
  /// SIGTERM; start() again brings it back on the same port (its state kept).
  void stop() {
    daemon_->listen = "127.0.0.1:" + std::to_string(daemon_->port());
    daemon_->terminate();
  }

  /// POST start, about seconds of the simulated protocol, POST stop: the session id.
  int64_t startSession() {
    const auto res = daemon_->client()->Post("/api/v1/sessions/start", "", "application/json");
    if (!res || res->status != 201) return 0;
    return nlohmann::json::parse(res->body)["session_id"].get<int64_t>();
  }
  bool stopSession() {
    const auto res = daemon_->client()->Post("/api/v1/sessions/stop", "", "application/json");
    return res && res->status == 200;
  }
  /// Waits until `samples` samples of the session are committed; false after timeout_s. A
  /// loaded machine (the sanitizers on 2 cores) may take seconds for a session's first frames.
  bool waitForSamples(int64_t sessionId, int64_t samples, double timeout_s = 30) {
    const auto cli = daemon_->client();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      const auto res = cli->Get("/api/v1/sessions/" + std::to_string(sessionId));
      if (res && res->status == 200 &&
          nlohmann::json::parse(res->body)["session"]["samples"].get<int64_t>() >= samples)
        return true;
      sleepFor(0.1);
    }
    return false;
  }
  /// A session of at least `seconds` and `samples` committed samples: its id (0 on failure).
  int64_t recordSession(double seconds, int64_t samples = 10) {
    const int64_t id = startSession();
    if (id == 0) return 0;
    sleepFor(seconds);
    const bool enough = waitForSamples(id, samples);
    return stopSession() && enough ? id : 0;
  }
  /// Waits until every session of this kiosk is done (processed); false after timeout_s.
  bool waitAllDone(double timeout_s = 120) {
    const auto cli = daemon_->client();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      const auto res = cli->Get("/api/v1/sessions?limit=1000");
      if (res && res->status == 200) {
        const nlohmann::json list = nlohmann::json::parse(res->body);
        bool done = !list["sessions"].empty();
        for (const auto& s : list["sessions"]) done = done && s["state"] == "done";
        if (done) return true;
      }
      sleepFor(0.2);
    }
    return false;
  }

 private:
  std::string name_;
  std::unique_ptr<ApiDaemon> daemon_;
};

/// A self-signed EC certificate for 127.0.0.1 and its key, as PEM files (openssl req); false
/// when openssl failed.
inline bool makeSelfSignedCertificate(const std::string& cert, const std::string& key) {
  return std::system(("openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes"
                      " -days 2 -subj /CN=127.0.0.1 -addext subjectAltName=IP:127.0.0.1 -keyout " +
                      key + " -out " + cert + " >/dev/null 2>&1").c_str()) == 0;
}

/// Records one short session on each kiosk at once and waits until all are processed.
inline void recordOnEach(const std::vector<Kiosk*>& kiosks, double seconds) {
  std::vector<int64_t> ids;
  for (Kiosk* k : kiosks) {
    ids.push_back(k->startSession());
    ASSERT_GT(ids.back(), 0) << k->daemon().log();
  }
  sleepFor(seconds);
  for (size_t i = 0; i < kiosks.size(); ++i) {
    EXPECT_TRUE(kiosks[i]->waitForSamples(ids[i], 10)) << kiosks[i]->daemon().log();
    ASSERT_TRUE(kiosks[i]->stopSession()) << kiosks[i]->daemon().log();
  }
  for (Kiosk* k : kiosks) ASSERT_TRUE(k->waitAllDone()) << k->daemon().log();
}

/// The real armcap-hub on a configuration the test writes.
class HubProcess {
 public:
  explicit HubProcess(const std::string& database) : database_(database) {
    dir_ = std::filesystem::temp_directory_path() /
           ("armcap-hub-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~HubProcess() {
    kill9();
    std::filesystem::remove_all(dir_);
  }
  HubProcess(const HubProcess&) = delete;
  HubProcess& operator=(const HubProcess&) = delete;

  /// [hub] lines besides database (metrics_listen port 0: never a clash between runs).
  std::string hubSettings = "pull_interval_s = 60\nrequest_timeout_s = 30\n";
  std::string metricsListen = "127.0.0.1:0";
  std::string extraKioskLines;  ///< appended to every [[kiosks]] table (fingerprint = ...)

  std::filesystem::path dir() const { return dir_; }

  void writeConfig(const std::vector<Kiosk*>& kiosks) {
    std::ofstream out(dir_ / "hub.toml");
    out << "[hub]\ndatabase = \"" << database_ << "\"\nmetrics_listen = \"" << metricsListen
        << "\"\n" << hubSettings;
    for (Kiosk* k : kiosks)
      out << "\n[[kiosks]]\nname = \"" << k->name() << "\"\npatient = \"Patient " << k->name()
          << "\"\nurl = \"" << k->url() << "\"\ntoken_file = \"" << k->tokenFile() << "\"\n"
          << extraKioskLines;
  }

  /// armcap-hub --config FILE args, with stdinText on its standard input: its exit code;
  /// stdout in `out`, stderr in `err`.
  int command(const std::vector<std::string>& args, std::string& out, std::string& err,
              const std::string& stdinText = "") {
    const std::string outPath = (dir_ / "command.out").string(), errPath = (dir_ / "command.err").string();
    const std::string inPath = (dir_ / "command.in").string();
    std::ofstream(inPath, std::ios::binary | std::ios::trunc) << stdinText;
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::dup2(::open(inPath.c_str(), O_RDONLY), STDIN_FILENO);
      ::dup2(::open(outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), STDOUT_FILENO);
      ::dup2(::open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), STDERR_FILENO);
      std::vector<std::string> argv = {kHubPath, "--config", (dir_ / "hub.toml").string()};
      argv.insert(argv.end(), args.begin(), args.end());
      std::vector<char*> pointers;
      for (std::string& a : argv) pointers.push_back(a.data());
      pointers.push_back(nullptr);
      ::execv(kHubPath.c_str(), pointers.data());
      ::_exit(127);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    out = readText(outPath);
    err = readText(errPath);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

  /// armcap-hub --once [args]: its exit code; stdout in `out`, stderr in `err`.
  int once(std::string& out, std::string& err, const std::vector<std::string>& args = {}) {
    std::vector<std::string> all = {"--once"};
    all.insert(all.end(), args.begin(), args.end());
    return command(all, out, err);
  }

  /// armcap-hub as a daemon; its stderr (the log) comes through a pipe to waitForLog().
  bool start() {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) return false;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fds[1], STDERR_FILENO);
      ::dup2(::open("/dev/null", O_WRONLY), STDOUT_FILENO);
      ::unsetenv("NOTIFY_SOCKET");
      const std::string config = (dir_ / "hub.toml").string();
      ::execl(kHubPath.c_str(), kHubPath.c_str(), "--config", config.c_str(), nullptr);
      ::_exit(127);
    }
    ::close(fds[1]);
    logFd_ = fds[0];
    return pid_ > 0;
  }

  /// Reads the daemon's log until a line containing `part` (the log so far in log()).
  bool waitForLog(const std::string& part, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      const size_t at = log_.find(part, scanned_);
      if (at != std::string::npos) {
        scanned_ = log_.find('\n', at);
        scanned_ = scanned_ == std::string::npos ? log_.size() : scanned_ + 1;
        return true;
      }
      const double left_ms =
          std::chrono::duration<double, std::milli>(deadline - std::chrono::steady_clock::now()).count();
      if (left_ms <= 0 || logFd_ < 0) return false;
      pollfd p{logFd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left_ms) + 1) <= 0) continue;
      char buffer[4096];
      const ssize_t n = ::read(logFd_, buffer, sizeof buffer);
      if (n <= 0) {
        ::close(logFd_);
        logFd_ = -1;
        continue;
      }
      log_.append(buffer, static_cast<size_t>(n));
    }
  }
  const std::string& log() const { return log_; }

  /// The port the daemon logged after `prefix` ("hub: metrics on http://127.0.0.1:"), 0 when
  /// it logs none within timeout_s; the log's reading position stays.
  int loggedPort(const std::string& prefix, double timeout_s = 30) {
    const size_t scannedBefore = scanned_;
    scanned_ = 0;
    int port = 0;
    if (waitForLog(prefix, timeout_s)) port = std::atoi(log_.c_str() + log_.find(prefix) + prefix.size());
    scanned_ = std::max(scanned_, scannedBefore);
    return port;
  }

  /// The daemon's /metrics text ("" when it did not answer); the port from its log.
  std::string metrics() {
    if (metricsPort_ == 0) metricsPort_ = loggedPort("hub: metrics on http://127.0.0.1:", 10);
    httplib::Client cli("127.0.0.1", metricsPort_);
    cli.set_read_timeout(10);
    const auto res = cli.Get("/metrics");
    return res && res->status == 200 ? res->body : "";
  }

  void signal(int sig) const {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
    if (logFd_ >= 0) ::close(logFd_);
    logFd_ = -1;
  }
  /// SIGTERM and wait: the exit code.
  int terminate() { return signalAndReap(pid_, SIGTERM); }

 private:
  std::string database_;
  std::filesystem::path dir_;
  pid_t pid_ = -1;
  int logFd_ = -1;
  std::string log_;
  size_t scanned_ = 0;
  int metricsPort_ = 0;
};

/// A PostgreSQL double as text -> the double (NULL -> NaN).
inline double pgReal(const std::optional<std::string>& text) {
  return text ? std::strtod(text->c_str(), nullptr) : std::nan("");
}

/// Equal as stored: both missing, or the same double bit for bit.
inline bool sameReal(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

}  // namespace armcap::test
