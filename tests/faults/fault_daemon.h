// Test helper for the fault tests: one real armcapd (sim camera and GPIO, both with control
// FIFOs, API on port 0) on a chosen state dir, with a fake systemd notify socket.
#pragma once

#include <armcap/daemon/storage.h>

#include <httplib.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace armcap::test {

namespace fs = std::filesystem;

inline const std::string kFaultArmcapd = std::string(ARMCAP_BINARY_DIR) + "/daemon/armcapd/armcapd";

inline std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void pause_s(double seconds) {
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
}

// Polls the database (opened afresh each time, as a second process would) until
// pred(storage) holds or timeout_s passes; a database not written yet or busy is retried.
template <typename Pred>
bool waitForDb(const std::string& database, double timeout_s, Pred pred) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    try {
      if (fs::exists(database)) {
        daemon::Storage storage(database);
        if (pred(storage)) return true;
      }
    } catch (const daemon::StorageError&) {
    }
    pause_s(0.1);
  }
  return false;
}

// A schedule window 12 h away from the current local time (jobs must wait).
inline std::string windowFarFromNow() {
  const time_t now = time(nullptr);
  tm parts{};
  localtime_r(&now, &parts);
  const int start = (parts.tm_hour + 12) % 24;
  char text[16];
  std::snprintf(text, sizeof text, "%02d:00-%02d:30", start, start);
  return text;
}

class FaultDaemon {
 public:
  explicit FaultDaemon(const std::string& name) {
    dir_ = fs::temp_directory_path() / ("armcap-faults-" + std::to_string(::getpid()) + "-" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    stateDir = (dir_ / "state").string();
    notifyFd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::strncpy(address.sun_path, (dir_ / "notify.sock").c_str(), sizeof address.sun_path - 1);
    ::bind(notifyFd_, reinterpret_cast<sockaddr*>(&address), sizeof address);
  }
  ~FaultDaemon() {
    if (pid_ > 0) kill9();
    ::close(notifyFd_);
    fs::remove_all(dir_);
  }
  FaultDaemon(const FaultDaemon&) = delete;
  FaultDaemon& operator=(const FaultDaemon&) = delete;

  // Written into armcapd.toml by start().
  std::string stateDir;
  std::string schedule = "immediate";
  std::string watchdogUsec;  ///< "" = WATCHDOG_USEC unset
  std::string cameraConfig;  ///< lines added to [camera] (e.g. "stall_timeout_s = 30\n")
  std::string extraConfig;   ///< appended verbatim (whole sections)

  fs::path dir() const { return dir_; }
  std::string database() const { return stateDir + "/armcap.db"; }
  std::string log() const { return slurp(dir_ / "armcapd.log"); }

  void start() {
    {
      std::ofstream config(dir_ / "armcapd.toml");
      config << "[camera]\nbackend = \"sim\"\nseed = 3\ncontrol = \""
             << (dir_ / "camera.fifo").string() << "\"\nreconnect_interval_s = 1.0\n"
             << cameraConfig;
      config << "[gpio]\nbackend = \"sim\"\ncontrol = \"" << (dir_ / "button.fifo").string()
             << "\"\n";
      config << "[storage]\nstate_dir = \"" << stateDir << "\"\n";
      config << "[jobs]\nschedule = \"" << schedule << "\"\n";
      config << "[api]\nlisten = \"127.0.0.1:0\"\n" << extraConfig;
    }
    fs::remove(fs::path(stateDir) / "api.port");
    const std::string configPath = (dir_ / "armcapd.toml").string();
    const std::string logPath = (dir_ / "armcapd.log").string();
    const std::string notifyPath = (dir_ / "notify.sock").string();
    pid_ = ::fork();
    if (pid_ == 0) {
      const int logFd = ::open(logPath.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      ::dup2(logFd, STDERR_FILENO);
      ::dup2(logFd, STDOUT_FILENO);
      ::setenv("NOTIFY_SOCKET", notifyPath.c_str(), 1);
      if (!watchdogUsec.empty()) ::setenv("WATCHDOG_USEC", watchdogUsec.c_str(), 1);
      ::execl(kFaultArmcapd.c_str(), kFaultArmcapd.c_str(), "--config", configPath.c_str(),
              nullptr);
      ::_exit(127);
    }
  }

  /// Waits for a notify datagram containing text; the datagram or "". Every datagram seen is
  /// kept in notifications().
  std::string waitNotify(const std::string& text, double timeout_s = 30) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      timeval tv{0, 100000};
      ::setsockopt(notifyFd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      char buffer[2048];
      const ssize_t n = ::recv(notifyFd_, buffer, sizeof buffer, 0);
      if (n > 0) {
        notifications_.emplace_back(buffer, static_cast<size_t>(n));
        if (notifications_.back().find(text) != std::string::npos) return notifications_.back();
      }
    }
    return "";
  }
  /// How many datagrams containing text arrive within seconds.
  int countNotify(const std::string& text, double seconds) {
    const size_t before = notifications_.size();
    waitNotify("\x01never\x01", seconds);
    int count = 0;
    for (size_t i = before; i < notifications_.size(); ++i)
      if (notifications_[i].find(text) != std::string::npos) ++count;
    return count;
  }

  void writeFifo(const std::string& name, const std::string& line) {
    const int fd = ::open((dir_ / name).c_str(), O_WRONLY | O_NONBLOCK);
    if (fd < 0) return;
    const std::string text = line + "\n";
    (void)!::write(fd, text.data(), text.size());
    ::close(fd);
  }
  void press() { writeFifo("button.fifo", "press"); }
  void camera(const std::string& command) { writeFifo("camera.fifo", command); }
  std::string leds() const { return slurp(dir_ / "button.fifo.leds"); }
  // Whether the LED reads lit at least once within ~1 s (the fault LED blinks).
  bool ledSeen(const std::string& name) const {
    for (int i = 0; i < 20; ++i) {
      if (leds().find(name + "=1") != std::string::npos) return true;
      pause_s(0.05);
    }
    return false;
  }

  /// GET (or POST) path on the API with the token; {status code, body}; {-1, ""} when
  /// unreachable.
  std::pair<int, std::string> get(const std::string& path, bool post = false) const {
    std::string port = slurp(fs::path(stateDir) / "api.port");
    if (port.empty()) port = portFromLog();  // a full disk has no room for api.port
    if (port.empty()) return {-1, ""};
    httplib::Client client("127.0.0.1", std::stoi(port));
    client.set_connection_timeout(5);
    client.set_read_timeout(10);
    std::string token = slurp(fs::path(stateDir) / "api.token");
    while (!token.empty() && (token.back() == '\n' || token.back() == ' ')) token.pop_back();
    client.set_bearer_token_auth(token.c_str());
    auto answer = post ? client.Post(path.c_str()) : client.Get(path.c_str());
    if (!answer) return {-1, ""};
    return {answer->status, answer->body};
  }

  /// The port of the log's last "api: listening on http://127.0.0.1:PORT" line, or "".
  std::string portFromLog() const {
    const std::string text = log();
    const std::string marker = "api: listening on http://127.0.0.1:";
    const size_t at = text.rfind(marker);
    if (at == std::string::npos) return "";
    const size_t begin = at + marker.size();
    const size_t end = text.find_first_not_of("0123456789", begin);
    return text.substr(begin, end - begin);
  }

  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == 0) return true;
    exitCode_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    pid_ = -1;
    return false;
  }
  /// Waits up to timeout_s for the process to end by itself; its exit code or -1.
  int waitExit(double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      if (!running()) return exitCode_;
      pause_s(0.05);
    }
    return -1;
  }
  int terminate() {
    if (pid_ <= 0) return exitCode_;
    ::kill(pid_, SIGTERM);
    return waitExit(30);
  }
  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

 private:
  fs::path dir_;
  int notifyFd_ = -1;
  pid_t pid_ = -1;
  int exitCode_ = -1;
  std::vector<std::string> notifications_;
};

}  // namespace armcap::test
