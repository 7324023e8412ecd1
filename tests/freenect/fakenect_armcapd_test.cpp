// armcapd with backend = "freenect" on fakenect's replay of the simulated dump (label
// system): a session from the simulated button, and the end of the dump as what an
// unplugged Kinect is to the daemon: the session is kept and processed, the fault shown.
#include <armcap/algo/depth_lifting.h>
#include <armcap/daemon/camera_check.h>
#include <armcap/daemon/mounting.h>
#include <armcap/daemon/storage.h>
#include <armcap/hal/camera_replay.h>

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace armcap::daemon {
namespace {
namespace fs = std::filesystem;

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// armcapd on dir/armcapd.toml as Debian's fakenect wrapper runs a program (LD_LIBRARY_PATH
// at fakenect's libfreenect, FAKENECT_PATH at the dump), stdout and stderr into logPath;
// notifyPath, when given, is its NOTIFY_SOCKET. Returns the child's pid (-1: fork failed).
pid_t startArmcapd(const fs::path& dir, const std::string& dump, const fs::path& logPath,
                   const std::string& notifyPath = "") {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  const int logFd = ::open(logPath.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  ::dup2(logFd, STDERR_FILENO);
  ::dup2(logFd, STDOUT_FILENO);
  ::setenv("LD_LIBRARY_PATH", ARMCAP_FAKENECT_DIR, 1);
  ::setenv("FAKENECT_PATH", dump.c_str(), 1);
  if (!notifyPath.empty()) ::setenv("NOTIFY_SOCKET", notifyPath.c_str(), 1);
  const std::string armcapd = std::string(ARMCAP_BINARY_DIR) + "/daemon/armcapd/armcapd";
  ::execl(armcapd.c_str(), armcapd.c_str(), "--config", (dir / "armcapd.toml").c_str(), nullptr);
  ::_exit(127);
}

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
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

TEST(FakenectArmcapd, ButtonSessionIsKeptAndProcessedWhenTheDumpEnds) {
  if (!fs::exists(std::string(ARMCAP_FAKENECT_DIR) + "/libfreenect.so.0.5"))
    GTEST_SKIP() << "fakenect's libfreenect.so.0.5 is not in " ARMCAP_FAKENECT_DIR
                    " (Debian: libfreenect0.5)";
  const char* dumps = std::getenv("ARMCAP_FAKENECT_DUMPS");
  ASSERT_NE(dumps, nullptr);
  const std::string dump = std::string(dumps) + "/sim";
  const fs::path dir = fs::temp_directory_path() / ("armcapd-fakenect-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream config(dir / "armcapd.toml");
    config << "[camera]\nbackend = \"freenect\"\nreconnect_interval_s = 1.0\n"
           << "[gpio]\nbackend = \"sim\"\ncontrol = \"" << (dir / "button.fifo").string() << "\"\n"
           << "[storage]\nstate_dir = \"" << (dir / "state").string() << "\"\n"
           << "[jobs]\nschedule = \"immediate\"\n"
           << "[api]\nlisten = \"127.0.0.1:0\"\n";
  }
  const std::string notifyPath = (dir / "notify.sock").string();
  const int notifyFd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, notifyPath.c_str(), sizeof address.sun_path - 1);
  ASSERT_EQ(::bind(notifyFd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  auto waitNotify = [&](const std::string& text, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      timeval tv{0, 200000};
      setsockopt(notifyFd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      char buffer[2048];
      const ssize_t n = ::recv(notifyFd, buffer, sizeof buffer, 0);
      if (n > 0 && std::string(buffer, static_cast<size_t>(n)).find(text) != std::string::npos)
        return std::string(buffer, static_cast<size_t>(n));
    }
    return std::string();
  };
  const fs::path logPath = dir / "armcapd.log";
  const pid_t pid = startArmcapd(dir, dump, logPath, notifyPath);
  ASSERT_GE(pid, 0);
  auto press = [&] {
    const int fd = ::open((dir / "button.fifo").c_str(), O_WRONLY | O_NONBLOCK);
    ASSERT_GE(fd, 0);
    EXPECT_EQ(::write(fd, "press\n", 6), 6);
    ::close(fd);
  };
  const std::string database = (dir / "state" / "armcap.db").string();

  // The dump plays from the camera's open: press as soon as the daemon is ready.
  ASSERT_NE(waitNotify("READY=1", 30), "") << readText(logPath);
  press();
  ASSERT_TRUE(waitFor(database, 10, [](Storage& s) { return s.session(1).has_value(); }))
      << readText(logPath);
  // The end of the dump ends the session as a lost camera: kept, cut short, then processed
  // at once ([jobs] schedule = "immediate").
  ASSERT_TRUE(waitFor(database, 60, [](Storage& s) {
    return s.session(1) && s.session(1)->state != SessionState::Recording;
  })) << readText(logPath);
  EXPECT_NE(waitNotify("STATUS=fault", 10), "") << readText(logPath);
  ASSERT_TRUE(waitFor(database, 120, [](Storage& s) {
    const auto info = s.session(1);
    return info && (info->state == SessionState::Done || info->state == SessionState::Failed);
  })) << readText(logPath);
  Storage storage(database);
  const SessionInfo info = *storage.session(1);
  EXPECT_EQ(info.state, SessionState::Done) << info.error;
  EXPECT_EQ(info.endReason, EndReason::CameraLost);
  EXPECT_TRUE(info.cutShort);
  EXPECT_NE(info.camera.find("freenect"), std::string::npos) << info.camera;
  // Pressed within the first 1.5 s of the 3.5 s dump (on a loaded machine READY may
  // come later): at least a second of it.
  EXPECT_GE(info.sampleCount, 30);
  const auto angles = storage.angles(1);
  EXPECT_GE(angles.size(), 30u);
  size_t estimated = 0;
  for (const AngleRow& row : angles) estimated += std::isnan(row.anglesDeg[3]) ? 0 : 1;
  EXPECT_GE(estimated, angles.size() * 9 / 10);

  const std::string log = readText(logPath);
  EXPECT_NE(log.find("camera lost: fakenect's dump " + dump +
                     " ended (libfreenect's event loop failed, as for an unplugged Kinect)"),
            std::string::npos)
      << log;
  // While the camera is gone a press starts nothing, and the daemon keeps trying to
  // reconnect (fakenect's dump plays once a process: each reopen ends at once again, said
  // once, not once per attempt).
  press();
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  EXPECT_FALSE(Storage(database).session(2).has_value());
  const std::string later = readText(logPath);
  EXPECT_NE(later.find("button press refused: camera unavailable"), std::string::npos) << later;
  size_t losses = 0;
  for (size_t at = later.find("camera: camera lost:"); at != std::string::npos;
       at = later.find("camera: camera lost:", at + 1))
    ++losses;
  EXPECT_EQ(losses, 1u) << later;
  EXPECT_EQ(::kill(pid, 0), 0);
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << readText(logPath);
  ::close(notifyFd);
  fs::remove_all(dir);
}

// "Camera moved" by the accelerometer: a box calibrated where the dump's camera stands (the
// state folder holds a good mounting and the still scene's reference: the depth of the
// dump's picture and the accelerometer's level gravity) and then knocked: a pure roll of 3
// deg about the optical axis, which only the accelerometer shows (DUMPS/still: the
// pictures stay the same; the depth alone reads a roll knock low, algo/calibration.md).
// The depth finds no rotation, gravity finds the 3 deg of roll: camera moved, within the
// dump's 32 s (two checks in a row after the knock at 4 s, also on a loaded machine).
TEST(FakenectArmcapd, AccelerometerThatTurnsIsACameraMoved) {
  if (!fs::exists(std::string(ARMCAP_FAKENECT_DIR) + "/libfreenect.so.0.5"))
    GTEST_SKIP() << "fakenect's libfreenect.so.0.5 is not in " ARMCAP_FAKENECT_DIR
                    " (Debian: libfreenect0.5)";
  const char* dumps = std::getenv("ARMCAP_FAKENECT_DUMPS");
  ASSERT_NE(dumps, nullptr);
  const std::string dump = std::string(dumps) + "/still";
  const fs::path dir = fs::temp_directory_path() / ("armcapd-fakenect-moved-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "state");

  // The calibration's state: the reference of the same still picture (through the
  // recording it was dumped from) and the accelerometer's gravity before the knock.
  hal::CameraReplay replay({std::string(dumps) + "/rec"});
  ASSERT_TRUE(replay.open()) << replay.lastError().message();
  ASSERT_TRUE(replay.start());
  hal::Frame frame;
  ASSERT_EQ(replay.read(frame, 0), hal::ReadStatus::Frame);
  SceneReference reference;
  reference.depth = algo::medianGrid({frameDepthGrid(frame, replay.info())});
  reference.frames = 1;
  reference.measuredAt = "2026-12-20T00:00:00Z";
  frame.gravity_C = std::array<double, 3>{0, 1, 0};  // the dump's level camera
  reference.gravity = measureGravity({frame}, replay.info(), "the test's reading");
  writeSceneReference((dir / "state" / "scene-reference.json").string(), reference);
  Mounting mounting;
  mounting.estimate.verdict = algo::MountingVerdict::Good;
  mounting.estimate.bodyFromCamera = algo::defaultBodyFromCamera(algo::Side::Right);
  mounting.measuredAt = reference.measuredAt;
  writeMountingFile((dir / "state" / "mounting.json").string(), mounting);
  {
    std::ofstream config(dir / "armcapd.toml");
    config << "[camera]\nbackend = \"freenect\"\nreconnect_interval_s = 1.0\n"
           << "stall_timeout_s = 3.0\n"
           << "[gpio]\nbackend = \"sim\"\ncontrol = \"" << (dir / "button.fifo").string() << "\"\n"
           << "[storage]\nstate_dir = \"" << (dir / "state").string() << "\"\n"
           << "[calibration]\ncheck_interval_s = 1.0\ncheck_frames = 3\n"
           << "[log]\nlevel = \"debug\"\n"
           << "[api]\nlisten = \"127.0.0.1:0\"\n";
  }
  const fs::path logPath = dir / "armcapd.log";
  const pid_t pid = startArmcapd(dir, dump, logPath);
  ASSERT_GE(pid, 0);
  const fs::path moved = dir / "state" / "camera-moved.json";
  for (int i = 0; i < 400 && !fs::exists(moved); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  const std::string log = readText(logPath);
  ASSERT_TRUE(fs::exists(moved)) << log;
  std::printf("%s", readText(moved).c_str());
  std::istringstream lines(log);
  std::string line;
  int before = 0;  // checks before the knock: gravity unchanged
  while (std::getline(lines, line))
    if (line.find("camera check:") != std::string::npos) {
      std::printf("%s\n", line.c_str());
      if (line.find("gravity (accelerometer) turned 0.00 deg") != std::string::npos) ++before;
    }
  EXPECT_GE(before, 1) << "no check saw the camera still before the knock";
  const std::string record = readText(moved);
  const auto number = [&](const std::string& key) {
    const size_t at = record.find("\"" + key + "\":");
    return at == std::string::npos ? std::nan("") : std::atof(record.c_str() + at + key.size() + 3);
  };
  EXPECT_NEAR(number("angle_deg"), 3.0, 0.2) << record;
  EXPECT_NEAR(std::abs(number("roll_deg")), 3.0, 0.2) << record;
  EXPECT_NEAR(number("tilt_deg"), 0.0, 0.2) << record;
  EXPECT_NE(log.find("camera check: camera moved: calibrate again"), std::string::npos) << log;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace armcap::daemon
