// System tests of the real armcapd binary on the simulated camera and GPIO (label system).
#include <armcap/algo/calibration.h>
#include <armcap/daemon/storage.h>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using namespace armcap::daemon;
namespace fs = std::filesystem;

namespace {

const std::string kArmcapd = std::string(ARMCAP_BINARY_DIR) + "/daemon/armcapd/armcapd";

void sleepFor(double seconds) {
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
}

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A schedule window that excludes the current local time (jobs must wait).
std::string windowAwayFromNow() {
  const time_t now = time(nullptr);
  tm parts{};
  localtime_r(&now, &parts);
  const int start = (parts.tm_hour + 12) % 24;
  char text[16];
  std::snprintf(text, sizeof text, "%02d:00-%02d:30", start, start);
  return text;
}

// One armcapd process on a temporary state directory, with a fake systemd notify socket.
class Armcapd {
 public:
  explicit Armcapd(const std::string& name) {
    dir_ =
        fs::temp_directory_path() / ("armcapd-system-" + std::to_string(::getpid()) + "-" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    notifyPath_ = (dir_ / "notify.sock").string();
    notifyFd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::strncpy(address.sun_path, notifyPath_.c_str(), sizeof address.sun_path - 1);
    EXPECT_EQ(::bind(notifyFd_, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
    schedule = "immediate";
  }
  ~Armcapd() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    ::close(notifyFd_);
    fs::remove_all(dir_);
  }

  // Settings written into armcapd.toml at start().
  std::string schedule;
  double maxDuration_s = 900;
  std::string cameraBackend = "sim";
  std::string extraCamera;
  std::string extraSession;  ///< more [session] keys
  std::string extraTables;   ///< whole tables appended ("[calibration]\n...")
  std::string watchdogUsec;  ///< "" = no watchdog (WATCHDOG_USEC unset)

  fs::path dir() const { return dir_; }
  std::string database() const { return (dir_ / "state" / "armcap.db").string(); }
  std::string log() const { return readText(dir_ / "armcapd.log"); }

  void writeConfig() {
    std::ofstream config(dir_ / "armcapd.toml");
    config << "[camera]\nbackend = \"" << cameraBackend << "\"\n";
    if (cameraBackend == "sim")
      config << "seed = 3\ncontrol = \"" << (dir_ / "camera.fifo").string() << "\"\n";
    config << extraCamera << "reconnect_interval_s = 1.0\n";
    config << "[gpio]\nbackend = \"sim\"\ncontrol = \"" << (dir_ / "button.fifo").string()
           << "\"\n";
    config << "[storage]\nstate_dir = \"" << (dir_ / "state").string() << "\"\n";
    config << "[jobs]\nschedule = \"" << schedule << "\"\n";
    config << "[session]\nmax_duration_s = " << maxDuration_s << "\n" << extraSession;
    config << "[api]\nlisten = \"127.0.0.1:0\"\n";  // tests run in parallel: any free port
    config << extraTables;
  }

  void start() {
    writeConfig();
    const std::string configPath = (dir_ / "armcapd.toml").string();
    const std::string logPath = (dir_ / "armcapd.log").string();
    pid_ = ::fork();
    ASSERT_GE(pid_, 0);
    if (pid_ == 0) {
      const int logFd = ::open(logPath.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      ::dup2(logFd, STDERR_FILENO);
      ::dup2(logFd, STDOUT_FILENO);
      ::setenv("NOTIFY_SOCKET", notifyPath_.c_str(), 1);
      if (!watchdogUsec.empty()) ::setenv("WATCHDOG_USEC", watchdogUsec.c_str(), 1);
      ::execl(kArmcapd.c_str(), kArmcapd.c_str(), "--config", configPath.c_str(), nullptr);
      ::_exit(127);
    }
  }

  // Waits for a datagram containing text; returns the whole datagram or "".
  std::string waitNotify(const std::string& text, double timeout_s = 30) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      timeval tv{0, 200000};
      setsockopt(notifyFd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      char buffer[2048];
      const ssize_t n = ::recv(notifyFd_, buffer, sizeof buffer, 0);
      if (n > 0) {
        const std::string message(buffer, static_cast<size_t>(n));
        notifications_.push_back(message);
        if (message.find(text) != std::string::npos) return message;
      }
    }
    return "";
  }

  void writeFifo(const std::string& name, const std::string& line) {
    const int fd = ::open((dir_ / name).c_str(), O_WRONLY | O_NONBLOCK);
    ASSERT_GE(fd, 0) << "cannot open " << name;
    const std::string text = line + "\n";
    EXPECT_EQ(::write(fd, text.data(), text.size()), static_cast<ssize_t>(text.size()));
    ::close(fd);
  }
  void press() { writeFifo("button.fifo", "press"); }
  void camera(const std::string& command) { writeFifo("camera.fifo", command); }
  std::string leds() { return readText(dir_ / "button.fifo.leds"); }
  // Whether the LED reads lit at least once over a short while (the fault LED blinks).
  bool ledSeen(const std::string& name) {
    for (int i = 0; i < 20; ++i) {
      if (leds().find(name + "=1") != std::string::npos) return true;
      sleepFor(0.05);
    }
    return false;
  }

  int terminate() {
    ::kill(pid_, SIGTERM);
    return waitExit();
  }
  void kill9() {
    ::kill(pid_, SIGKILL);
    waitExit();
  }
  int waitExit() {
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  bool running() const { return pid_ > 0 && ::kill(pid_, 0) == 0; }
  void hangUp() { ::kill(pid_, SIGHUP); }

  const std::vector<std::string>& notifications() const { return notifications_; }

 private:
  fs::path dir_;
  std::string notifyPath_;
  int notifyFd_ = -1;
  pid_t pid_ = -1;
  std::vector<std::string> notifications_;
};

// The REST API of a daemon whose state folder is state (its port and token files).
std::unique_ptr<httplib::Client> apiClient(const fs::path& state) {
  auto api = std::make_unique<httplib::Client>("127.0.0.1", std::stoi(readText(state / "api.port")));
  std::string token = readText(state / "api.token");
  token.erase(token.find_last_not_of(" \n") + 1);
  api->set_bearer_token_auth(token.c_str());
  return api;
}

// Polls the database until pred(storage) or timeout.
template <typename Pred>
bool waitFor(const std::string& database, double timeout_s, Pred pred) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(database)) {
      try {
        Storage storage(database);
        if (pred(storage)) return true;
      } catch (const StorageError&) {
      }
    }
    sleepFor(0.2);
  }
  return false;
}

// The tilt, roll and yaw of a session's stored body_from_camera (right arm), printed.
armcap::algo::MountingAngles sessionMountingAngles(const SessionInfo& info, const char* what) {
  armcap::algo::Mat3 rotation;
  std::copy(info.bodyFromCamera->begin(), info.bodyFromCamera->end(), rotation.begin());
  const armcap::algo::MountingAngles angles =
      armcap::algo::mountingAngles(rotation, armcap::algo::Side::Right);
  std::printf("%s: mounting tilt %.2f roll %.2f yaw %.2f deg (truth 20, 0, 0)\n", what,
              angles.tilt_deg, angles.roll_deg, angles.yaw_deg);
  return angles;
}

// Polls the API's status until its state is `state` or timeout_s passed.
bool waitForState(httplib::Client& api, const std::string& state, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    const auto res = api.Get("/api/v1/status");
    if (res && res->status == 200 && nlohmann::json::parse(res->body)["state"] == state)
      return true;
    sleepFor(0.1);
  }
  return false;
}

// Calibrates by a long press of the sim button: waits for the calibration to start (the
// press is read by the event loop, which a loaded machine may make late) and to end.
void calibrateByLongPress(Armcapd& daemon, httplib::Client& api) {
  daemon.writeFifo("button.fifo", "hold 3.5");
  ASSERT_TRUE(waitForState(api, "calibrating", 30)) << daemon.log();
  ASSERT_TRUE(waitForState(api, "idle", 30)) << daemon.log();
}

// Truth (one row per captured frame) interpolated at time t; NaN outside.
double truthAt(const std::vector<AngleRow>& truth, double t, int joint) {
  if (truth.empty() || t < truth.front().time_s || t > truth.back().time_s) return kMissing;
  size_t k = 1;
  while (k < truth.size() && truth[k].time_s < t) ++k;
  if (k >= truth.size()) return truth.back().anglesDeg[joint];
  const AngleRow& a = truth[k - 1];
  const AngleRow& b = truth[k];
  const double w = (t - a.time_s) / (b.time_s - a.time_s);
  return a.anglesDeg[joint] + w * (b.anglesDeg[joint] - a.anglesDeg[joint]);
}

}  // namespace

TEST(ArmcapdSystem, VersionAndCheckConfig) {
  ASSERT_TRUE(fs::exists(kArmcapd)) << kArmcapd;
  EXPECT_EQ(std::system((kArmcapd + " --version > /dev/null").c_str()), 0);
  const fs::path bad =
      fs::temp_directory_path() / ("armcapd-bad-" + std::to_string(::getpid()) + ".toml");
  std::ofstream(bad) << "[jobs]\nschedule = \"1am\"\n";
  const std::string command = kArmcapd + " --check-config " + bad.string() + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  char line[512] = {};
  ASSERT_NE(std::fgets(line, sizeof line, pipe), nullptr);
  EXPECT_NE(::pclose(pipe), 0);
  EXPECT_EQ(std::string(line), "armcapd: " + bad.string() +
                                   ":2: [jobs] schedule: expected \"HH:MM-HH:MM\" or \"immediate\", "
                                   "got \"1am\"\n");
  fs::remove(bad);
}

// The README's main job in miniature: press, 20 s of the protocol, press, the job at once,
// then the stored angles against the simulator's truth.
TEST(ArmcapdSystem, RecordTwentySecondsProcessAndMatchTheTruth) {
  Armcapd daemon("record");
  daemon.start();
  const std::string ready = daemon.waitNotify("READY=1");
  ASSERT_NE(ready, "") << daemon.log();
  EXPECT_NE(ready.find("STATUS=idle"), std::string::npos) << ready;
  EXPECT_TRUE(daemon.ledSeen("ready"));

  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.session(1).has_value(); }))
      << daemon.log();
  EXPECT_TRUE(daemon.ledSeen("recording"));
  sleepFor(20);
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 240, [](Storage& s) {
    const auto info = s.session(1);
    return info && (info->state == SessionState::Done || info->state == SessionState::Failed);
  })) << daemon.log();

  Storage storage(daemon.database());
  const SessionInfo info = *storage.session(1);
  ASSERT_EQ(info.state, SessionState::Done) << info.error << "\n" << daemon.log();
  EXPECT_EQ(info.endReason, EndReason::Button);
  EXPECT_FALSE(info.cutShort);
  EXPECT_NEAR(info.duration_s, 20.0, 1.5);
  // How many frames the sim delivers depends on the machine's load (a late reader misses
  // frames, as with a real Kinect; bench_daemon measures the rate). What must hold: every
  // frame the capture thread took in this session reached SQLite.
  EXPECT_GE(info.sampleCount, 100);
  const std::string log = daemon.log();
  const std::string stopped = "session 1 stopped (button): ";
  const size_t at = log.find(stopped);
  ASSERT_NE(at, std::string::npos) << log;
  long long frames = -1, samples = -2;
  std::sscanf(log.c_str() + at + stopped.size(), "%lld frames, %lld samples", &frames, &samples);
  EXPECT_EQ(frames, samples) << "samples lost between the capture thread and SQLite";
  EXPECT_EQ(samples, info.sampleCount);
  EXPECT_NE(log.find("processed"), std::string::npos);

  const auto angles = storage.angles(1);
  const auto truth = storage.truthAngles(1);
  ASSERT_GE(angles.size(), 450u);  // 30 Hz over ~20 s, resampled
  ASSERT_EQ(truth.size(), static_cast<size_t>(info.sampleCount));
  double sumSquares[4] = {0, 0, 0, 0};
  int count[4] = {0, 0, 0, 0};
  for (const AngleRow& row : angles) {
    for (int j = 0; j < 4; ++j) {
      const double expected = truthAt(truth, row.time_s, j);
      if (std::isnan(row.anglesDeg[j]) || std::isnan(expected)) continue;
      sumSquares[j] += (row.anglesDeg[j] - expected) * (row.anglesDeg[j] - expected);
      ++count[j];
    }
  }
  double meanRms = 0;
  for (int j = 0; j < 4; ++j) {
    // Most of the grid carries an estimate (a loaded machine drops frames: gaps stay empty).
    ASSERT_GT(count[j], static_cast<int>(angles.size() / 2)) << "joint " << j;
    const double rms = std::sqrt(sumSquares[j] / count[j]);
    std::printf("joint %d: RMS %.2f deg over %d samples\n", j, rms, count[j]);
    // The paper's Table I: under 5 deg on average. The simulator has no soft tissue or
    // marker offsets, so it does better (0.1-1.6 deg measured): 5 deg per joint is the bound.
    EXPECT_LT(rms, 5.0) << "joint " << j;
    meanRms += rms / 4;
  }
  EXPECT_LT(meanRms, 3.0);
  EXPECT_EQ(storage.jointSummary(1).size(), 4u);
  EXPECT_TRUE(storage.resultFile(1, "angles.csv").has_value());
  EXPECT_TRUE(storage.resultFile(1, "report.json").has_value());

  // SIGTERM: STOPPING=1, exit 0, database intact.
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_NE(daemon.waitNotify("STOPPING=1", 2), "");
  EXPECT_EQ(storage.integrityCheck(), "ok");
}

// Mean RMS (deg, over the four joints) of a processed session against the simulator's truth.
double meanRmsAgainstTruth(Storage& storage, int64_t id) {
  const auto angles = storage.angles(id);
  const auto truth = storage.truthAngles(id);
  double mean = 0;
  for (int j = 0; j < 4; ++j) {
    double sum = 0;
    int n = 0;
    for (const AngleRow& row : angles) {
      const double expected = truthAt(truth, row.time_s, j);
      if (std::isnan(row.anglesDeg[j]) || std::isnan(expected)) continue;
      sum += (row.anglesDeg[j] - expected) * (row.anglesDeg[j] - expected);
      ++n;
    }
    if (n == 0) return kMissing;
    mean += std::sqrt(sum / n) / 4;
  }
  return mean;
}

// The installer's calibration: the sheet on the seat, the button held 3.5 s (the long press
// fires at 3 s, still held), then a session with the hidden mounting processed with the
// measured one. The camera reports no body_from_camera, as a live one.
TEST(ArmcapdSystem, LongPressCalibratesAndTheNextSessionUsesIt) {
  Armcapd daemon("calibrate");
  daemon.extraCamera = "tilt_deg = 20.0\nturn_deg = 4.0\nhide_mounting = true\n";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  const fs::path state = daemon.dir() / "state";
  const std::unique_ptr<httplib::Client> client = apiClient(state);
  httplib::Client& api = *client;
  auto status = [&] { return nlohmann::json::parse(api.Get("/api/v1/status")->body); };

  // Never calibrated: assumed (or, once the first idle check measured it, gravity only),
  // and GET says there is none.
  EXPECT_FALSE(status()["mounting"]["calibrated"].get<bool>());
  EXPECT_NE(status()["mounting"]["kind"], "calibration");
  EXPECT_EQ(api.Get("/api/v1/calibration")->status, 404);

  daemon.camera("scene calibration");
  sleepFor(0.3);
  daemon.writeFifo("button.fifo", "hold 3.5");
  // Calibrating while still held: ready and recording alternate.
  ASSERT_TRUE(waitForState(api, "calibrating", 30)) << daemon.log();
  EXPECT_TRUE(daemon.ledSeen("ready"));
  EXPECT_TRUE(daemon.ledSeen("recording"));
  EXPECT_EQ(api.Post("/api/v1/calibration", "", "application/json")->status, 409);
  EXPECT_EQ(api.Post("/api/v1/sessions/start", "", "application/json")->status, 409);
  ASSERT_TRUE(waitFor(daemon.database(), 20, [&](Storage&) {
    return fs::exists(state / "mounting.json") && status()["state"] == "idle";
  })) << daemon.log();
  EXPECT_EQ(daemon.log().find("session 1 started"), std::string::npos)
      << "the long press must not start a session";

  const nlohmann::json file = nlohmann::json::parse(readText(state / "mounting.json"));
  EXPECT_EQ(file["verdict"], "good") << file.dump();
  const double tilt = file["tilt_deg"].get<double>();
  EXPECT_NEAR(tilt, 20.0, 1.5) << file.dump();
  std::printf("calibration: tilt %.2f roll %.2f yaw %.2f deg, spread %.2f deg, %d frames\n", tilt,
              file["roll_deg"].get<double>(), file["yaw_deg"].get<double>(),
              file["spread_deg"].get<double>(), file["frames_used"].get<int>());
  EXPECT_EQ(nlohmann::json::parse(api.Get("/api/v1/calibration")->body), file);
  const nlohmann::json m = status()["mounting"];
  EXPECT_TRUE(m["calibrated"].get<bool>()) << m.dump();
  EXPECT_EQ(m["status"], "calibrated");
  EXPECT_EQ(m["measured_at"], file["measured_at"]);
  EXPECT_DOUBLE_EQ(m["tilt_deg"].get<double>(), tilt);
  EXPECT_EQ(m["last_attempt"]["verdict"], "good");

  // A short session on the session scene, processed with the measured mounting.
  daemon.camera("scene session");
  sleepFor(0.3);
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.session(1).has_value(); }))
      << daemon.log();
  EXPECT_EQ(api.Post("/api/v1/calibration", "", "application/json")->status, 409);
  sleepFor(6);
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 120, [](Storage& s) {
    const auto info = s.session(1);
    return info && (info->state == SessionState::Done || info->state == SessionState::Failed);
  })) << daemon.log();
  Storage storage(daemon.database());
  const SessionInfo info = *storage.session(1);
  ASSERT_EQ(info.state, SessionState::Done) << info.error;
  ASSERT_TRUE(info.bodyFromCamera.has_value());
  for (int i = 0; i < 9; ++i)
    EXPECT_DOUBLE_EQ((*info.bodyFromCamera)[i], file["body_from_camera"][i].get<double>()) << i;
  const nlohmann::json used = nlohmann::json::parse(info.mounting);
  EXPECT_TRUE(used["calibrated"].get<bool>()) << info.mounting;
  EXPECT_EQ(used["status"], "calibrated");
  EXPECT_EQ(used["measured_at"], file["measured_at"]);
  const nlohmann::json meta = nlohmann::json::parse(api.Get("/api/v1/sessions/1")->body);
  EXPECT_EQ(meta["session"]["mounting"]["status"], "calibrated") << meta["session"].dump();
  // Independent of the calibration code: the simulator's own joint angles. A session this
  // short is coarse whatever the mounting (6 s: 5.7 deg mean RMS on the true mounting and
  // 13.8 on the default one in test_calibrate_cli's golden run; 6.9 measured here).
  const double rms = meanRmsAgainstTruth(storage, 1);
  std::printf("calibrated session: mean RMS %.2f deg against the truth\n", rms);
  EXPECT_LT(rms, 9.0);
  EXPECT_EQ(daemon.terminate(), 0);
}

// "Camera moved": calibrated by the long press, the camera is checked every 2 s while idle
// against the still scene kept from the calibration capture. The subject moving in the
// chair and a knock of 0.5 deg are not a move; `move 5 0 0` (5 deg about the camera's x
// axis, the simulator's fault command) is, within two checks, with the angle within 1 deg:
// status, LED (fault blinking beside ready), log, and the next session's mounting, API and
// report.json say so; a new calibration clears it. Before any calibration there is no
// reference, and no check.
TEST(ArmcapdSystem, CameraMovedAfterCalibrationIsShownAndFlagsSessions) {
  Armcapd daemon("moved");
  daemon.extraCamera = "tilt_deg = 20.0\nturn_deg = 4.0\nhide_mounting = true\n";
  daemon.extraTables = "[calibration]\ncapture_s = 3.0\ncheck_interval_s = 2.0\n";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  const fs::path state = daemon.dir() / "state";
  const std::unique_ptr<httplib::Client> client = apiClient(state);
  httplib::Client& api = *client;
  auto check = [&] {
    return nlohmann::json::parse(api.Get("/api/v1/status")->body)["mounting"]["camera_check"];
  };
  // Polls the status until `wanted` new checks were seen, the camera is moved, or timeout_s
  // (a loaded machine checks less often); returns the checks' angles (each check once).
  auto watchChecks = [&](double timeout_s, size_t wanted) {
    std::vector<double> angles;
    std::string lastAt;
    for (double t = 0; t < timeout_s && angles.size() < wanted; t += 0.2) {
      const nlohmann::json c = check();
      if (c["last_checked_at"].is_string() && c["last_checked_at"] != lastAt) {
        lastAt = c["last_checked_at"];
        angles.push_back(c["last_angle_deg"].is_number() ? c["last_angle_deg"].get<double>()
                                                         : std::nan(""));
        std::printf("check %s: %s\n", lastAt.c_str(), c["last_reason"].get<std::string>().c_str());
      }
      if (c["moved"].get<bool>()) break;
      sleepFor(0.2);
    }
    return angles;
  };
  auto recordSession = [&](int64_t id) {
    daemon.press();
    EXPECT_TRUE(waitFor(daemon.database(), 10, [&](Storage& s) { return s.session(id).has_value(); }))
        << daemon.log();
    sleepFor(2);
    daemon.press();
    EXPECT_TRUE(waitFor(daemon.database(), 120, [&](Storage& s) {
      const auto info = s.session(id);
      return info && (info->state == SessionState::Done || info->state == SessionState::Failed);
    })) << daemon.log();
    Storage storage(daemon.database());
    return *storage.session(id);
  };
  auto calibrate = [&] {
    daemon.camera("scene calibration");
    sleepFor(0.3);
    calibrateByLongPress(daemon, api);
    daemon.camera("scene session");
  };

  EXPECT_EQ(check()["status"], "no reference (not calibrated)");
  EXPECT_EQ(watchChecks(2.5, 1).size(), 0u) << "no reference, no check";

  ASSERT_NO_FATAL_FAILURE(calibrate());
  ASSERT_TRUE(fs::exists(state / "mounting.json")) << daemon.log();
  ASSERT_TRUE(fs::exists(state / "scene-reference.json")) << daemon.log();
  // The subject doing the protocol in the chair (the reference has the empty chair).
  const std::vector<double> still = watchChecks(90, 2);
  ASSERT_GE(still.size(), 2u) << daemon.log();
  for (double a : still) EXPECT_LT(a, 0.5) << daemon.log();
  EXPECT_EQ(check()["status"], "ok");
  const SessionInfo before = recordSession(1);
  EXPECT_FALSE(nlohmann::json::parse(before.mounting)["camera_moved"].get<bool>()) << before.mounting;

  daemon.camera("move 0.5 0 0");
  watchChecks(90, 1);  // a check under way may have taken its frames before the knock
  const std::vector<double> small = watchChecks(90, 2);
  ASSERT_GE(small.size(), 2u) << daemon.log();
  // Measured 0.53-0.88 (the roll is the least pinned axis here, up to 1.4 seen): under the
  // threshold, never two in a row above it.
  for (double a : small) EXPECT_LT(a, 2.0) << daemon.log();
  EXPECT_FALSE(check()["moved"].get<bool>());

  daemon.camera("move 5 0 0");
  watchChecks(90, 100);
  const nlohmann::json moved = check();
  ASSERT_TRUE(moved["moved"].get<bool>()) << moved.dump() << "\n" << daemon.log();
  std::printf("camera moved: %s\n", moved.dump().c_str());
  EXPECT_NEAR(moved["moved_angle_deg"].get<double>(), 5.0, 1.0);
  EXPECT_EQ(moved["status"], "camera moved: calibrate again");
  const nlohmann::json status = nlohmann::json::parse(api.Get("/api/v1/status")->body);
  EXPECT_EQ(status["mounting"]["status"], "camera moved: calibrate again");
  EXPECT_TRUE(daemon.ledSeen("fault"));
  EXPECT_TRUE(daemon.ledSeen("ready"));
  EXPECT_NE(daemon.log().find("camera check: camera moved: calibrate again"), std::string::npos);
  EXPECT_TRUE(fs::exists(state / "camera-moved.json"));

  const SessionInfo after = recordSession(2);
  ASSERT_EQ(after.state, SessionState::Done) << after.error;
  const nlohmann::json used = nlohmann::json::parse(after.mounting);
  EXPECT_TRUE(used["camera_moved"].get<bool>()) << after.mounting;
  EXPECT_EQ(used["status"], "camera moved: calibrate again");
  EXPECT_NEAR(used["camera_moved_deg"].get<double>(), 5.0, 1.0);
  const nlohmann::json meta = nlohmann::json::parse(api.Get("/api/v1/sessions/2")->body);
  EXPECT_TRUE(meta["session"]["mounting"]["camera_moved"].get<bool>()) << meta.dump();
  Storage storage(daemon.database());
  const auto report = storage.resultFile(2, "report.json");
  ASSERT_TRUE(report.has_value());
  EXPECT_TRUE(nlohmann::json::parse(*report)["session_mounting"]["camera_moved"].get<bool>());

  // Calibrated again where it now stands: cleared, and the checks agree with the new reference.
  ASSERT_NO_FATAL_FAILURE(calibrate());
  EXPECT_FALSE(check()["moved"].get<bool>()) << daemon.log();
  EXPECT_FALSE(fs::exists(state / "camera-moved.json"));
  const std::vector<double> again = watchChecks(90, 1);
  ASSERT_GE(again.size(), 1u) << daemon.log();
  for (double a : again) EXPECT_LT(a, 0.5);
  EXPECT_EQ(daemon.terminate(), 0);
}

// A knock that only rolls the camera 3 deg (`move 0 3 0`), the camera level so that the
// floor shows (the simulated camera stands where the reach stays in view: tilted up, it is
// lower and sees only the wall): the idle check (the subject in the chair) reads the roll from the
// depth (3.0 deg here; at the paper's 20 deg, where the wall alone stays in view and the
// chair's edges pin the roll, the depth reads about 1.6 deg of it and the depth planes see
// no roll at all: only an accelerometer catches it, tests/freenect) and the camera is moved.
// The calibration keeps the depth planes' gravity (tilt and roll, the floor in view).
TEST(ArmcapdSystem, RollKnockIsACameraMoved) {
  Armcapd daemon("rolled");
  daemon.extraCamera = "tilt_deg = 0.0\nhide_mounting = true\n";
  daemon.extraTables = "[calibration]\ncapture_s = 3.0\ncheck_interval_s = 2.0\n";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  const std::unique_ptr<httplib::Client> client = apiClient(daemon.dir() / "state");
  auto check = [&] {
    return nlohmann::json::parse(client->Get("/api/v1/status")->body)["mounting"]["camera_check"];
  };
  daemon.camera("scene calibration");
  sleepFor(0.3);
  ASSERT_NO_FATAL_FAILURE(calibrateByLongPress(daemon, *client));
  daemon.camera("scene session");
  const nlohmann::json reference =
      nlohmann::json::parse(readText(daemon.dir() / "state" / "scene-reference.json"))["gravity"];
  ASSERT_TRUE(reference.is_object()) << daemon.log();
  EXPECT_EQ(reference["status"], "found") << reference.dump();
  // Still: two checks, neither moved.
  std::string lastAt;
  int still = 0;
  for (double t = 0; t < 90 && still < 2; t += 0.2) {
    const nlohmann::json c = check();
    if (c["last_checked_at"].is_string() && c["last_checked_at"] != lastAt) {
      lastAt = c["last_checked_at"];
      ++still;
      std::printf("check %s: %s\n", lastAt.c_str(), c["last_reason"].get<std::string>().c_str());
      // Gravity compared (the tilt at least; the roll when both were measured within 1 deg).
      EXPECT_LT(c["last_gravity_change_deg"].get<double>(), 1.0) << c.dump();
    }
    sleepFor(0.2);
  }
  ASSERT_EQ(still, 2) << daemon.log();
  EXPECT_FALSE(check()["moved"].get<bool>()) << daemon.log();

  daemon.camera("move 0 3 0");
  nlohmann::json c = check();
  for (double t = 0; t < 40 && !c["moved"].get<bool>(); t += 0.2) {
    sleepFor(0.2);
    c = check();
  }
  ASSERT_TRUE(c["moved"].get<bool>()) << c.dump() << "\n" << daemon.log();
  std::printf("rolled: %s\n", c.dump().c_str());
  EXPECT_NEAR(c["moved_angle_deg"].get<double>(), 3.0, 0.5);
  EXPECT_EQ(daemon.terminate(), 0);
}

// Without a calibration the idle checks measure gravity (here the depth planes: the sim
// camera has no accelerometer), and sessions use it: the camera tilted up 20 deg, the
// session's stored body_from_camera is within 1.5 deg of it in tilt and roll (the yaw stays
// the default's), and status, the session's metadata and report.json say "gravity only".
// A session started at once after start-up, before the first idle check measured gravity,
// starts on the default mounting; a check on its own frames measures gravity and the
// session is stored and processed on it.
TEST(ArmcapdSystem, SessionStartedBeforeAnyGravityGetsItFromItsOwnFrames) {
  Armcapd daemon("early");
  daemon.extraCamera = "tilt_deg = 20.0\nhide_mounting = true\n";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.session(1).has_value(); }))
      << daemon.log();
  Storage storage(daemon.database());
  ASSERT_TRUE(waitFor(daemon.database(), 60, [](Storage& s) {
    const nlohmann::json m = nlohmann::json::parse(s.session(1)->mounting, nullptr, false);
    return m.is_object() && m["kind"] == "gravity";
  })) << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 60, [](Storage& s) {
    const auto info = s.session(1);
    return info && (info->state == SessionState::Done || info->state == SessionState::Failed);
  })) << daemon.log();
  const std::string log = daemon.log();
  // Unless the idle check 2 s after start-up won the race (a very slow start):
  if (log.find("session 1 started") < log.find("gravity: gravity (depth planes)"))
    EXPECT_NE(log.find("session 1: gravity only: tilt measured, roll and yaw assumed (not "
                       "calibrated), measured on its first frames"),
              std::string::npos)
        << log;
  const SessionInfo info = *storage.session(1);
  ASSERT_EQ(info.state, SessionState::Done) << info.error;
  ASSERT_TRUE(info.bodyFromCamera.has_value());
  const armcap::algo::MountingAngles angles = sessionMountingAngles(info, "early session");
  EXPECT_NEAR(angles.tilt_deg, 20.0, 1.5);
  EXPECT_NEAR(angles.roll_deg, 0.0, 1.5);
  const auto report = storage.resultFile(1, "report.json");
  ASSERT_TRUE(report.has_value());
  EXPECT_EQ(nlohmann::json::parse(*report)["session_mounting"]["kind"], "gravity");
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(ArmcapdSystem, SessionWithoutCalibrationUsesMeasuredGravity) {
  Armcapd daemon("gravity");
  daemon.extraCamera = "tilt_deg = 20.0\nhide_mounting = true\n";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  const fs::path state = daemon.dir() / "state";
  const std::unique_ptr<httplib::Client> client = apiClient(state);
  httplib::Client& api = *client;
  auto mounting = [&] {
    return nlohmann::json::parse(api.Get("/api/v1/status")->body)["mounting"];
  };
  nlohmann::json m = mounting();
  for (int i = 0; i < 600 && m["kind"] != "gravity"; ++i) {  // seconds under ASan
    sleepFor(0.1);
    m = mounting();
  }
  ASSERT_EQ(m["kind"], "gravity") << m.dump() << "\n" << daemon.log();
  std::printf("box mounting: %s\n", m.dump().c_str());
  EXPECT_FALSE(m["calibrated"].get<bool>());
  EXPECT_EQ(m["status"], "gravity only: tilt measured, roll and yaw assumed (not calibrated)");
  EXPECT_EQ(m["source"], "gravity (depth planes)");
  EXPECT_NEAR(m["tilt_deg"].get<double>(), 20.0, 1.5);
  EXPECT_TRUE(m["measured_at"].is_string());
  EXPECT_EQ(m["camera_check"]["status"], "no reference (not calibrated)");
  const std::string log = daemon.log();
  const size_t at = log.find("gravity: gravity (depth planes), tilt");
  ASSERT_NE(at, std::string::npos) << log;
  std::printf("%s\n", log.substr(at, log.find('\n', at) - at).c_str());

  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.session(1).has_value(); }))
      << daemon.log();
  sleepFor(1.5);
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 60, [](Storage& s) {
    const auto info = s.session(1);
    return info && (info->state == SessionState::Done || info->state == SessionState::Failed);
  })) << daemon.log();
  Storage storage(daemon.database());
  const SessionInfo info = *storage.session(1);
  const nlohmann::json used = nlohmann::json::parse(info.mounting);
  EXPECT_FALSE(used["calibrated"].get<bool>()) << info.mounting;
  EXPECT_EQ(used["kind"], "gravity") << info.mounting;
  EXPECT_EQ(used["status"], "gravity only: tilt measured, roll and yaw assumed (not calibrated)");
  EXPECT_EQ(used["source"], "gravity (depth planes)");
  ASSERT_TRUE(info.bodyFromCamera.has_value());
  const armcap::algo::MountingAngles angles = sessionMountingAngles(info, "session from gravity");
  EXPECT_NEAR(angles.tilt_deg, 20.0, 1.5);
  EXPECT_NEAR(angles.roll_deg, 0.0, 1.5);
  EXPECT_NEAR(angles.yaw_deg, 0.0, 1e-6);
  const nlohmann::json meta = nlohmann::json::parse(api.Get("/api/v1/sessions/1")->body);
  EXPECT_EQ(meta["session"]["mounting"]["kind"], "gravity") << meta["session"].dump();
  const auto report = storage.resultFile(1, "report.json");
  ASSERT_TRUE(report.has_value());
  EXPECT_EQ(nlohmann::json::parse(*report)["session_mounting"]["kind"], "gravity");
  EXPECT_EQ(daemon.terminate(), 0);
}

// The simulator that knows its own mounting: sessions and the box's status say the same
// ("mounting given by the camera"), neither calibrated nor assumed.
TEST(ArmcapdSystem, CameraGivenMountingHasItsOwnWordsEverywhere) {
  Armcapd daemon("camera-mounting");
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  const std::unique_ptr<httplib::Client> client = apiClient(daemon.dir() / "state");
  const nlohmann::json m =
      nlohmann::json::parse(client->Get("/api/v1/status")->body)["mounting"];
  EXPECT_EQ(m["kind"], "camera") << m.dump();
  EXPECT_EQ(m["status"], "mounting given by the camera (not calibrated)");
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.session(1).has_value(); }))
      << daemon.log();
  sleepFor(1.0);
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 20, [](Storage& s) {
    const auto info = s.session(1);
    return info && !info->mounting.empty() && info->state != SessionState::Recording;
  })) << daemon.log();
  const nlohmann::json used = nlohmann::json::parse(Storage(daemon.database()).session(1)->mounting);
  EXPECT_EQ(used["kind"], "camera") << used.dump();
  EXPECT_EQ(used["status"], m["status"]);
  EXPECT_FALSE(used["calibrated"].get<bool>());
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(ArmcapdSystem, CameraUnpluggedMidSessionThenBack) {
  Armcapd daemon("unplug");
  daemon.schedule = windowAwayFromNow();
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.sampleCount(1) > 30; }));
  daemon.camera("unplug");
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) {
    return s.session(1) && s.session(1)->state != SessionState::Recording;
  })) << daemon.log();
  {
    Storage storage(daemon.database());
    const SessionInfo info = *storage.session(1);
    EXPECT_EQ(info.state, SessionState::Queued);  // kept and queued for the night
    EXPECT_EQ(info.endReason, EndReason::CameraLost);
    EXPECT_TRUE(info.cutShort);
    EXPECT_GT(info.sampleCount, 30);
    EXPECT_EQ(storage.queueLength(), 1);
  }
  EXPECT_NE(daemon.waitNotify("STATUS=fault", 5), "") << daemon.log();
  EXPECT_TRUE(daemon.ledSeen("fault"));
  // A press while in fault is refused: no new session.
  daemon.press();
  sleepFor(1.0);
  EXPECT_FALSE(Storage(daemon.database()).session(2).has_value());
  EXPECT_NE(daemon.log().find("button press refused: camera unavailable"), std::string::npos);
  // The camera comes back: the daemon reconnects by itself and records again.
  daemon.camera("replug");
  EXPECT_NE(daemon.waitNotify("STATUS=idle", 10), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.sampleCount(2) > 10; }))
      << daemon.log();
  EXPECT_TRUE(daemon.running());
  EXPECT_EQ(daemon.terminate(), 0);
  // The session open at SIGTERM is closed and kept, cut short by the shutdown.
  Storage storage(daemon.database());
  EXPECT_EQ(storage.session(2)->endReason, EndReason::Shutdown);
  EXPECT_TRUE(storage.session(2)->cutShort);
  EXPECT_EQ(storage.session(2)->state, SessionState::Queued);
  EXPECT_EQ(storage.queueLength(), 2);
}

TEST(ArmcapdSystem, MaximumDurationEndsTheSession) {
  Armcapd daemon("maxduration");
  daemon.schedule = windowAwayFromNow();
  daemon.maxDuration_s = 3;
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 15, [](Storage& s) {
    return s.session(1) && s.session(1)->state == SessionState::Queued;
  })) << daemon.log();
  const SessionInfo info = *Storage(daemon.database()).session(1);
  EXPECT_EQ(info.endReason, EndReason::MaxDuration);
  EXPECT_NEAR(info.duration_s, 3.0, 0.7);
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(ArmcapdSystem, MissingCameraAtStartIsAFaultNotAnExit) {
  Armcapd daemon("nocamera");
  daemon.cameraBackend = "replay";
  daemon.extraCamera = "path = \"/nonexistent/recording\"\n";
  daemon.start();
  const std::string ready = daemon.waitNotify("READY=1");
  ASSERT_NE(ready, "") << daemon.log();
  EXPECT_NE(ready.find("STATUS=fault"), std::string::npos) << ready;
  EXPECT_TRUE(daemon.ledSeen("fault"));
  daemon.press();
  sleepFor(0.5);
  EXPECT_TRUE(daemon.running());
  EXPECT_FALSE(Storage(daemon.database()).session(1).has_value());
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(ArmcapdSystem, SighupReloadsLiveKeysAndNamesTheOthers) {
  Armcapd daemon("sighup");
  daemon.schedule = windowAwayFromNow();
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.maxDuration_s = 2;              // live
  daemon.extraCamera = "subject = 2\n";  // needs a restart
  daemon.writeConfig();
  daemon.hangUp();
  sleepFor(1.0);
  EXPECT_NE(daemon.log().find("configuration reloaded"), std::string::npos) << daemon.log();
  EXPECT_NE(daemon.log().find("[camera] changed but need a restart"), std::string::npos)
      << daemon.log();
  daemon.press();  // the new maximum applies to this session
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) {
    return s.session(1) && s.session(1)->endReason == EndReason::MaxDuration;
  })) << daemon.log();
  // A broken file is refused and the daemon keeps running on the old settings.
  std::ofstream(daemon.dir() / "armcapd.toml") << "[jobs]\nschedule = \"soon\"\n";
  daemon.hangUp();
  sleepFor(0.5);
  EXPECT_NE(daemon.log().find("configuration not reloaded"), std::string::npos);
  EXPECT_TRUE(daemon.running());
  EXPECT_EQ(daemon.terminate(), 0);
}

// kill -9 at random moments, over and over: the database stays intact, no committed frame
// is lost, cut sessions are interrupted and stay processable, and no queued job is lost.
TEST(ArmcapdSystem, KillNineAtRandomMomentsLosesNothingCommitted) {
  Armcapd daemon("kill9");
  daemon.schedule = windowAwayFromNow();  // jobs accumulate: none may vanish
  std::mt19937 random(20261212);
  std::vector<int64_t> committedBeforeKill;
  const int rounds = 6;
  for (int round = 0; round < rounds; ++round) {
    daemon.start();
    ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
    daemon.press();
    const int64_t session = round + 1;
    ASSERT_TRUE(waitFor(daemon.database(), 10, [&](Storage& s) {
      return s.session(session).has_value();
    })) << daemon.log();
    sleepFor(0.5 + (random() % 2500) / 1000.0);
    const int64_t committed = Storage(daemon.database()).sampleCount(session);
    daemon.kill9();
    committedBeforeKill.push_back(committed);

    Storage storage(daemon.database());
    ASSERT_EQ(storage.integrityCheck(), "ok") << "round " << round;
    EXPECT_GE(storage.sampleCount(session), committed) << "round " << round;
  }
  // One more start runs the recovery of the last kill.
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  EXPECT_EQ(daemon.terminate(), 0);
  Storage storage(daemon.database());
  EXPECT_EQ(storage.integrityCheck(), "ok");
  for (int round = 0; round < rounds; ++round) {
    const auto info = storage.session(round + 1);
    ASSERT_TRUE(info);
    EXPECT_EQ(info->state, SessionState::Interrupted) << "session " << round + 1;
    EXPECT_TRUE(info->cutShort);
    EXPECT_GE(info->sampleCount, committedBeforeKill[round]);
    const auto job = storage.jobForSession(round + 1);
    ASSERT_TRUE(job) << "session " << round + 1 << " has no job";
    EXPECT_EQ(job->state, JobState::Queued);
  }
  EXPECT_EQ(storage.queueLength(), rounds);
  EXPECT_NE(daemon.log().find("recovered after an unclean stop"), std::string::npos);

  // Interrupted sessions stay processable: with the window open they are processed.
  daemon.schedule = "immediate";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  EXPECT_TRUE(waitFor(daemon.database(), 300, [](Storage& s) {
    const auto info = s.session(1);
    return info && info->state == SessionState::Done;
  })) << daemon.log();
  EXPECT_TRUE(Storage(daemon.database()).session(1)->cutShort);
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(ArmcapdSystem, KeepRecordingWritesTheSessionImages) {
  Armcapd daemon("keep");
  daemon.schedule = windowAwayFromNow();
  daemon.extraSession = "keep_recording = true\n";
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.sampleCount(1) > 20; }));
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) {
    return s.session(1) && s.session(1)->state == SessionState::Queued;
  }));
  const SessionInfo info = *Storage(daemon.database()).session(1);
  const fs::path recording = daemon.dir() / "state" / "recordings" / "session-1";
  EXPECT_EQ(info.recordingPath, recording.string());
  EXPECT_TRUE(fs::exists(recording / "camera.json"));
  // One rgb.txt line per stored sample (a recording of hal/recording.md, replayable).
  std::ifstream index(recording / "rgb.txt");
  int frames = 0;
  for (std::string line; std::getline(index, line);)
    if (!line.empty() && line[0] != '#') ++frames;
  EXPECT_EQ(frames, info.sampleCount);
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(ArmcapdSystem, WatchdogIsFedWhileTheThreadsRun) {
  Armcapd daemon("watchdog");
  daemon.schedule = windowAwayFromNow();
  daemon.watchdogUsec = "1000000";  // WatchdogSec=1: pings every 0.5 s
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  EXPECT_NE(daemon.waitNotify("WATCHDOG=1", 3), "");
  EXPECT_NE(daemon.waitNotify("WATCHDOG=1", 3), "");
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(ArmcapdSystem, StalledCameraCutsTheSessionAndRecovers) {
  Armcapd daemon("stall");
  daemon.schedule = windowAwayFromNow();
  daemon.start();
  ASSERT_NE(daemon.waitNotify("READY=1"), "") << daemon.log();
  daemon.press();
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) { return s.sampleCount(1) > 10; }));
  daemon.camera("stall 4");  // no frames for 4 s; [camera] stall_timeout_s is 2 s
  ASSERT_TRUE(waitFor(daemon.database(), 10, [](Storage& s) {
    return s.session(1) && s.session(1)->state == SessionState::Queued;
  })) << daemon.log();
  const SessionInfo info = *Storage(daemon.database()).session(1);
  EXPECT_EQ(info.endReason, EndReason::CameraLost);
  EXPECT_TRUE(info.cutShort);
  EXPECT_NE(daemon.log().find("camera stalled: no frame for"), std::string::npos) << daemon.log();
  // Frames resume: the daemon reopens the camera and is idle again.
  EXPECT_NE(daemon.waitNotify("STATUS=idle", 15), "") << daemon.log();
  EXPECT_EQ(daemon.terminate(), 0);
}
