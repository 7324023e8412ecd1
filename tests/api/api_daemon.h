// Test helper: one real armcapd (sim camera, sim GPIO, port 0) on a temporary state dir,
// and an HTTP(S) client for it. Shared by the API system tests and bench_api.
#pragma once

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

namespace armcap::test {

namespace fs = std::filesystem;

inline const std::string kArmcapdPath = std::string(ARMCAP_BINARY_DIR) + "/daemon/armcapd/armcapd";

inline std::string readText(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void sleepFor(double seconds) {
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
}

/// Signals a child (unless sig is 0), waits for it and forgets it (pid = -1): its exit code,
/// 128 + the signal when a signal ended it.
inline int signalAndReap(pid_t& pid, int sig) {
  if (sig != 0) ::kill(pid, sig);
  int status = 0;
  ::waitpid(pid, &status, 0);
  pid = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

class ApiDaemon {
 public:
  explicit ApiDaemon(const std::string& name) {
    dir_ = fs::temp_directory_path() / ("armcap-api-" + std::to_string(::getpid()) + "-" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "state");
  }
  ~ApiDaemon() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    fs::remove_all(dir_);
  }
  ApiDaemon(const ApiDaemon&) = delete;
  ApiDaemon& operator=(const ApiDaemon&) = delete;

  // Written into armcapd.toml by start().
  std::string listen = "127.0.0.1:0";
  std::string tlsCert, tlsKey;
  bool tlsSelfSigned = false;  ///< [api] tls = "self-signed": armcapd makes STATE_DIR/tls-cert.pem
  std::string schedule = "immediate";
  bool keepRecording = false;  ///< [session] keep_recording: images in STATE_DIR/recordings
  std::string apiLimits;       ///< more [api] lines ("request_timeout_s = 2\n")
  std::string storageLines;    ///< more [storage] lines ("retention_days = 30\n")

  fs::path dir() const { return dir_; }
  bool https() const { return tlsSelfSigned || !tlsCert.empty(); }
  /// The certificate the API serves (the client's trust anchor); "" over HTTP.
  std::string certificate() const {
    return tlsSelfSigned ? (stateDir() / "tls-cert.pem").string() : tlsCert;
  }
  fs::path stateDir() const { return dir_ / "state"; }
  std::string log() const { return readText(dir_ / "armcapd.log"); }
  int port() const { return port_; }
  const std::string& token() const { return token_; }
  pid_t pid() const { return pid_; }

  /// Starts armcapd and waits (up to timeout_s) for STATE_DIR/api.port; false on timeout.
  bool start(double timeout_s = 30) { return launch() && waitForApi(timeout_s); }

  /// Writes armcapd.toml and starts armcapd, without waiting for anything.
  bool launch() {
    {
      std::ofstream config(dir_ / "armcapd.toml");
      config << "[camera]\nbackend = \"sim\"\nseed = 3\n";
      config << "[gpio]\nbackend = \"sim\"\ncontrol = \"" << (dir_ / "button.fifo").string()
             << "\"\n";
      config << "[storage]\nstate_dir = \"" << stateDir().string() << "\"\n" << storageLines;
      config << "[api]\nlisten = \"" << listen << "\"\n";
      if (!tlsCert.empty())
        config << "tls_cert = \"" << tlsCert << "\"\ntls_key = \"" << tlsKey << "\"\n";
      if (tlsSelfSigned) config << "tls = \"self-signed\"\n";
      config << apiLimits;
      config << "[jobs]\nschedule = \"" << schedule << "\"\n";
      if (keepRecording) config << "[session]\nkeep_recording = true\n";
    }
    const std::string configPath = (dir_ / "armcapd.toml").string();
    const std::string logPath = (dir_ / "armcapd.log").string();
    pid_ = ::fork();
    if (pid_ < 0) return false;
    if (pid_ == 0) {
      const int logFd = ::open(logPath.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      ::dup2(logFd, STDERR_FILENO);
      ::dup2(logFd, STDOUT_FILENO);
      ::unsetenv("NOTIFY_SOCKET");
      ::execl(kArmcapdPath.c_str(), kArmcapdPath.c_str(), "--config", configPath.c_str(), nullptr);
      ::_exit(127);
    }
    return true;
  }

  /// Waits (up to timeout_s) for STATE_DIR/api.port, then reads the port and the token;
  /// false on timeout or when armcapd ended.
  bool waitForApi(double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      const std::string portText = readText(stateDir() / "api.port");
      if (!portText.empty()) {
        port_ = std::stoi(portText);
        token_ = readText(stateDir() / "api.token");
        while (!token_.empty() && (token_.back() == '\n' || token_.back() == ' '))
          token_.pop_back();
        return true;
      }
      if (!running()) return false;
      sleepFor(0.05);
    }
    return false;
  }

  /// A client with the right token (or none / another when given), keep-alive, no delay.
  std::unique_ptr<httplib::Client> client(const std::string& bearer = "*") const {
    const std::string scheme = https() ? "https://" : "http://";
    auto cli = std::make_unique<httplib::Client>(scheme + "127.0.0.1:" + std::to_string(port_));
    cli->set_tcp_nodelay(true);  // 26 ms per keep-alive request without it (measured)
    cli->set_connection_timeout(5);
    cli->set_read_timeout(20);
    if (https()) {
      cli->set_ca_cert_path(certificate().c_str());
      cli->enable_server_certificate_verification(true);
    }
    const std::string token = bearer == "*" ? token_ : bearer;
    if (!token.empty()) cli->set_bearer_token_auth(token.c_str());
    return cli;
  }

  /// Polls GET /api/v1/status until the box is idle with its camera up (or timeout_s
  /// passes): what a client must wait for before starting a session, since the API answers
  /// before the camera has sent its first frame (armcapd starts in fault "camera not opened
  /// yet"). camera.ok as well as state: a status served before the daemon's first status
  /// refresh says "idle" with camera.ok false.
  bool waitUntilIdle(double timeout_s = 30) const {
    const auto cli = client();
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      const auto res = cli->Get("/api/v1/status");
      if (res && res->status == 200) {
        const nlohmann::json status = nlohmann::json::parse(res->body, nullptr, false);
        if (status.is_object() && status.value("state", "") == "idle" &&
            status.contains("camera") && status["camera"].value("ok", false))
          return true;
      }
      sleepFor(0.05);
    }
    return false;
  }

  void press() {
    const int fd = ::open((dir_ / "button.fifo").c_str(), O_WRONLY | O_NONBLOCK);
    if (fd < 0) throw std::runtime_error("cannot open the button FIFO");
    const ssize_t n = ::write(fd, "press\n", 6);
    ::close(fd);
    if (n != 6) throw std::runtime_error("cannot press the button");
  }

  bool running() const {
    if (pid_ <= 0) return false;
    int status = 0;
    return ::waitpid(pid_, &status, WNOHANG) == 0;
  }

  /// SIGTERM and wait: the exit code (128 + signal when killed).
  int terminate() { return signalAndReap(pid_, SIGTERM); }

 private:
  fs::path dir_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::string token_;
};

}  // namespace armcap::test
