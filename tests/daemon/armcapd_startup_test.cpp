// What armcapd's start-up checks and shows: `--check-config` runs every check start-up runs
// on the file, and the status snapshot right after a command (label system).
#include <armcap/daemon/appliance.h>
#include <armcap/daemon/config.h>
#include <armcap/daemon/settings.h>

#include "appliance_impl.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace fs = std::filesystem;
using namespace armcap::daemon;

namespace {

const std::string kArmcapd = std::string(ARMCAP_BINARY_DIR) + "/daemon/armcapd/armcapd";

// A folder of its own under /tmp, removed at the end (tests run in parallel).
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() /
              ("armcapd-startup-" + std::to_string(::getpid()) + "-" + name)) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

struct ProcessRun {
  int exitCode = -1;
  std::vector<std::string> lines;  ///< stdout and stderr, without the newlines
};

// Runs armcapd with args (each shell-safe: temporary paths), at most 120 s (a daemon that
// did not stop would otherwise hold the test until CTest's timeout).
ProcessRun runArmcapd(const std::string& args) {
  ProcessRun run;
  const std::string command = "timeout 120 " + kArmcapd + " " + args + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return run;
  char line[2048];
  while (std::fgets(line, sizeof line, pipe)) {
    std::string text(line);
    if (!text.empty() && text.back() == '\n') text.pop_back();
    run.lines.push_back(text);
  }
  const int status = ::pclose(pipe);
  run.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  return run;
}

// A config the daemon could run with (sim camera, no GPIO), plus extra tables.
fs::path writeConfig(const TempDir& dir, const std::string& extra) {
  const fs::path path = dir.path() / "armcapd.toml";
  std::ofstream(path) << "[camera]\nbackend = \"sim\"\n[gpio]\nbackend = \"none\"\n"
                      << "[storage]\nstate_dir = \"" << (dir.path() / "state").string() << "\"\n"
                      << "[api]\nlisten = \"127.0.0.1:0\"\n"
                      << extra;
  return path;
}

}  // namespace

// Caught in review: --check-config skipped the marker pipeline's tables ([markers],
// [tracker], [depth]) and said "valid" for a file the daemon then refused at start.
TEST(ArmcapdStartup, CheckConfigRefusesWhatStartUpRefusesWithTheSameLine) {
  ASSERT_TRUE(fs::exists(kArmcapd)) << kArmcapd;
  TempDir dir("bogus");
  const fs::path config = writeConfig(dir, "[markers]\nbogus = 1\n");  // bogus: line 10
  const std::string expected = config.string() + ":10: [markers] bogus: unknown key";

  const ProcessRun check = runArmcapd("--check-config " + config.string());
  EXPECT_NE(check.exitCode, 0);
  ASSERT_EQ(check.lines.size(), 1u);
  EXPECT_EQ(check.lines[0], "armcapd: " + expected);

  // The daemon itself on the same file: the same line (the one key table reads every table
  // before start-up), then exit 1.
  const ProcessRun start = runArmcapd("--config " + config.string());
  EXPECT_EQ(start.exitCode, 1);
  ASSERT_FALSE(start.lines.empty());
  EXPECT_EQ(start.lines.back(), "armcapd: " + expected);
}

TEST(ArmcapdStartup, CheckConfigAcceptsTheMarkerPipelinesKeys) {
  TempDir dir("markers");
  const fs::path config =
      writeConfig(dir,
                  "[markers]\nsize_m = 0.06\n[tracker]\nmax_features = 40\n[depth]\nsampling = "
                  "\"median\"\n");
  const ProcessRun check = runArmcapd("--check-config " + config.string());
  EXPECT_EQ(check.exitCode, 0);
  ASSERT_FALSE(check.lines.empty());
  EXPECT_EQ(check.lines[0], "# " + config.string() + ": valid; effective settings:");
  // A bad value there, not only an unknown key, is refused too.
  const fs::path bad = writeConfig(dir, "[depth]\nsampling = \"mean\"\n");
  const ProcessRun refused = runArmcapd("--check-config " + bad.string());
  EXPECT_NE(refused.exitCode, 0);
  ASSERT_EQ(refused.lines.size(), 1u);
  EXPECT_EQ(
      refused.lines[0].rfind(
          "armcapd: " + bad.string() +
              ":10: [depth] sampling: expected \"plane\" | \"median\" | \"paper\", got \"mean\"",
          0),
      0u)
      << refused.lines[0];
}

// The IK's [ik] table (joint ranges, velocity and torque limits) is armcapd's too: accepted,
// and a bad value refused before start with the line `armcap process --config` gives.
TEST(ArmcapdStartup, CheckConfigReadsTheIkTable) {
  TempDir dir("ik");
  const fs::path config =
      writeConfig(dir, "[ik]\nrotation_range_deg = [-120.0, 120.0]\nmax_velocity_deg_s = 300.0\n");
  const ProcessRun check = runArmcapd("--check-config " + config.string());
  EXPECT_EQ(check.exitCode, 0);
  const fs::path bad = writeConfig(dir, "[ik]\nrotation_range_deg = [120.0, -120.0]\n");
  const ProcessRun refused = runArmcapd("--check-config " + bad.string());
  EXPECT_NE(refused.exitCode, 0);
  ASSERT_EQ(refused.lines.size(), 1u);
  EXPECT_EQ(refused.lines[0],
            "armcapd: " + bad.string() +
                ":10: [ik] rotation_range_deg: expected min < max, both in [-360, 360], got "
                "[120, -120]");
}

namespace {

// What a command's reply saw: the reply, and the status at that instant of the loop (the
// REST handler answers from the reply, and the client's next GET reads that snapshot).
using Seen = std::pair<SessionReply, StatusSnapshot>;

Seen command(Appliance& appliance, bool start) {
  auto seen = std::make_shared<std::promise<Seen>>();
  auto future = seen->get_future();
  auto reply = [&appliance, seen](const SessionReply& r) {
    seen->set_value({r, appliance.status()});
  };
  if (start)
    appliance.requestStart(reply);
  else
    appliance.requestStop(reply);
  // Generous: a loaded 2-core machine; the loop answers in milliseconds.
  if (future.wait_for(std::chrono::seconds(60)) != std::future_status::ready) return {};
  return future.get();
}

// ready, recording, processing, fault (hal::Led order).
std::array<bool, 4> leds(bool ready, bool recording) { return {ready, recording, false, false}; }

}  // namespace

// Caught in review: right after a start, GET /api/v1/status said state "recording" with
// the LEDs still ready=true recording=false: the snapshot copied the LEDs last drawn, which
// the 62.5 ms LED timer redraws later.
TEST(ArmcapdStartup, StatusLedsFollowTheStateAtTheSameInstant) {
  TempDir dir("leds");
  // Jobs wait for a window 12 h away: after the stop the box is idle, not processing.
  const time_t now = time(nullptr);
  tm parts{};
  localtime_r(&now, &parts);
  char window[16];
  std::snprintf(window, sizeof window, "%02d:00-%02d:30", (parts.tm_hour + 12) % 24,
                (parts.tm_hour + 12) % 24);
  const DaemonConfig config = parseConfig(
      "[camera]\nbackend = \"sim\"\nseed = 3\n[gpio]\nbackend = \"sim\"\ncontrol = \"" +
          (dir.path() / "button.fifo").string() + "\"\n[storage]\nstate_dir = \"" +
          (dir.path() / "state").string() + "\"\n[jobs]\nschedule = \"" + window + "\"\n",
      "leds.toml");
  Appliance appliance(config, "");
  int rc = -1;
  std::thread loop([&] { rc = appliance.run(); });

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!appliance.status().cameraOk && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  StatusSnapshot idle = appliance.status();
  EXPECT_TRUE(idle.cameraOk) << "the sim camera did not come up in 60 s";

  if (idle.cameraOk) {
    const Seen started = command(appliance, true);
    EXPECT_TRUE(started.first.accepted) << started.first.reason;
    EXPECT_EQ(started.second.state, "recording");
    EXPECT_EQ(started.second.leds, leds(false, true));

    const Seen stopped = command(appliance, false);
    EXPECT_TRUE(stopped.first.accepted) << stopped.first.reason;
    EXPECT_EQ(stopped.second.state, "idle");
    EXPECT_EQ(stopped.second.leds, leds(true, false));
  }
  appliance.requestShutdown();
  loop.join();
  EXPECT_EQ(rc, 0);
}

// [camera] device reached only openni2 (review): freenect's index is set from it too.
TEST(ArmcapdStartup, CameraDeviceReachesTheBackendItNames) {
  const DaemonConfig freenect =
      parseConfig("[camera]\nbackend = \"freenect\"\ndevice = \"2\"\n", "f.toml");
  EXPECT_EQ(cameraSettingsFrom(freenect.camera).backend, "freenect");
  EXPECT_EQ(cameraSettingsFrom(freenect.camera).freenect.deviceIndex, 2);
  const DaemonConfig first = parseConfig("[camera]\nbackend = \"freenect\"\n", "f.toml");
  EXPECT_EQ(cameraSettingsFrom(first.camera).freenect.deviceIndex, 0);
  const DaemonConfig openni2 = parseConfig("[camera]\ndevice = \"1d27/0601@2/5\"\n", "o.toml");
  EXPECT_EQ(cameraSettingsFrom(openni2.camera).openni2.uri, "1d27/0601@2/5");
}

// --check-config prints every key of every table; that output, as a file, is valid and
// prints the same settings again.
TEST(ArmcapdStartup, CheckConfigOutputIsAConfigurationOfTheSameSettings) {
  TempDir dir("roundtrip");
  const fs::path config = writeConfig(
      dir, "[ik]\nelbow_range_deg = [2.5, 140]\n[tracker]\nmax_features = 44\n"
           "[pipeline]\nmax_gap_s = 0.3\n[subject]\nside = \"left\"\n");
  const ProcessRun first = runArmcapd("--check-config " + config.string());
  ASSERT_EQ(first.exitCode, 0);
  ASSERT_FALSE(first.lines.empty());
  const fs::path shown = dir.path() / "shown.toml";
  {
    std::ofstream out(shown);
    for (size_t i = 1; i < first.lines.size(); ++i) out << first.lines[i] << "\n";
  }
  const ProcessRun second = runArmcapd("--check-config " + shown.string());
  ASSERT_EQ(second.exitCode, 0);
  ASSERT_EQ(second.lines.size(), first.lines.size());
  for (size_t i = 1; i < first.lines.size(); ++i) EXPECT_EQ(second.lines[i], first.lines[i]);
  // Every key of the table is printed, the processing tables' too.
  size_t keyLines = 0;
  for (size_t i = 1; i < first.lines.size(); ++i)
    keyLines += first.lines[i].find(" = ") != std::string::npos;
  EXPECT_EQ(keyLines, armcap::daemon::settingKeys().size());
  auto has = [&](const std::string& line) {
    return std::find(first.lines.begin(), first.lines.end(), line) != first.lines.end();
  };
  EXPECT_TRUE(has("elbow_range_deg = [2.5, 140.0]"));
  EXPECT_TRUE(has("max_features = 44"));
  EXPECT_TRUE(has("max_gap_s = 0.3"));
  EXPECT_TRUE(has("side = \"left\""));
  EXPECT_TRUE(has("debounce_s = 0.03"));
}

// [gpio]'s wiring keys reach hal::GpioConfig, and their defaults are the HAL's.
TEST(ArmcapdStartup, GpioWiringReachesTheHal) {
  const armcap::hal::GpioConfig halDefaults;
  const armcap::hal::GpioConfig defaults = gpioConfigFrom(parseConfig("", "g.toml").gpio);
  EXPECT_EQ(defaults.buttonActiveLow, halDefaults.buttonActiveLow);
  EXPECT_EQ(defaults.ledActiveLow, halDefaults.ledActiveLow);
  EXPECT_DOUBLE_EQ(defaults.debounce_s, halDefaults.debounce_s);
  EXPECT_EQ(defaults.buttonLine, halDefaults.buttonLine);
  EXPECT_EQ(defaults.chip, halDefaults.chip);
  const armcap::hal::GpioConfig wired = gpioConfigFrom(
      parseConfig("[gpio]\nbutton_active_low = false\nled_active_low = true\ndebounce_s = 0.08\n"
                  "button_line = 5\n",
                  "g.toml")
          .gpio);
  EXPECT_FALSE(wired.buttonActiveLow);
  EXPECT_TRUE(wired.ledActiveLow);
  EXPECT_DOUBLE_EQ(wired.debounce_s, 0.08);
  EXPECT_EQ(wired.buttonLine, 5);
}

// The simulated camera's mounting and calibration sheet reach both of its scenes.
TEST(ArmcapdStartup, SimMountingAndSheetReachTheSimulatedCamera) {
  const DaemonConfig c = parseConfig(
      "[camera]\nbackend = \"sim\"\ntilt_deg = 21\nturn_deg = 5\nroll_deg = -1\n"
      "hide_mounting = true\nsheet_yaw_deg = 4\nsheet_lean_deg = 1\n",
      "s.toml");
  const CameraSettings s = cameraSettingsFrom(c.camera);
  EXPECT_DOUBLE_EQ(s.sim.mounting.tilt_deg, 21);
  EXPECT_DOUBLE_EQ(s.sim.mounting.turn_deg, 5);
  EXPECT_DOUBLE_EQ(s.sim.mounting.roll_deg, -1);
  EXPECT_FALSE(s.sim.publishMounting);
  ASSERT_EQ(s.sim.calibration.sheets.size(), 1u);
  EXPECT_DOUBLE_EQ(s.sim.calibration.sheets[0].yaw_deg, 4);
  EXPECT_DOUBLE_EQ(s.sim.calibration.sheets[0].lean_deg, 1);
  const std::shared_ptr<ProtocolScene> sheet = makeCalibrationScene(s.sim);
  ASSERT_EQ(sheet->sheets().size(), 1u);
  EXPECT_DOUBLE_EQ(sheet->sheets()[0].placement.yaw_deg, 4);
  EXPECT_FALSE(sheet->bodyFromCamera().has_value());
  EXPECT_DOUBLE_EQ(makeProtocolScene(s.sim)->settings().mounting.turn_deg, 5);
}

// [camera] loop was parsed and never used (review): it reaches the replay camera, and an
// .oni file, which OpenNI2 cannot rewind, is refused with that reason rather than ignored.
TEST(ArmcapdStartup, ReplayLoopReachesTheCamera) {
  const DaemonConfig looping =
      parseConfig("[camera]\nbackend = \"replay\"\npath = \"/rec\"\nloop = true\n", "r.toml");
  EXPECT_TRUE(cameraSettingsFrom(looping.camera).replay.loop);
  const DaemonConfig once =
      parseConfig("[camera]\nbackend = \"replay\"\npath = \"/rec\"\n", "r.toml");
  EXPECT_FALSE(cameraSettingsFrom(once.camera).replay.loop);
  const DaemonConfig oni =
      parseConfig("[camera]\nbackend = \"replay\"\npath = \"/rec/s.oni\"\nloop = true\n", "r.toml");
  const auto made = makeCamera(cameraSettingsFrom(oni.camera));
  ASSERT_FALSE(made);
  EXPECT_EQ(made.status().message(),
            "camera 'replay': loop needs a recording directory; /rec/s.oni is an .oni file, "
            "which plays once");
}
