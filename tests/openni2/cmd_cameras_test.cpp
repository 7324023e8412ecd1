// `armcap cameras` end to end: the real armcap binary, loading the sandbox libOpenNI2 (and
// so the virtual driver) through LD_LIBRARY_PATH; its listing, rate, the .oni it records,
// and its one-line error when no camera is plugged in.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <string>

namespace {

struct CommandRun {
  int exitCode = -1;
  std::string out, err;
};

// Runs armcap with the virtual camera in the given state; stdout and stderr apart.
CommandRun armcap(const std::string& args, const std::string& cameraState) {
  const std::string dir =
      std::string(::testing::TempDir()) + "armcap-cameras-" + std::to_string(::getpid());
  const std::string control = dir + ".control", out = dir + ".out", err = dir + ".err";
  std::ofstream(control) << cameraState << "\n";
  const std::string command =
      "LD_LIBRARY_PATH=" ARMCAP_OPENNI2_SANDBOX " ARMCAP_VCAM_CONTROL=" + control +
      " " ARMCAP_BINARY_DIR "/daemon/armcap/armcap cameras " + args + " >" + out + " 2>" + err;
  CommandRun run;
  const int status = std::system(command.c_str());
  run.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  auto slurp = [](const std::string& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  run.out = slurp(out);
  run.err = slurp(err);
  std::remove(control.c_str());
  std::remove(out.c_str());
  std::remove(err.c_str());
  return run;
}

double reportedRate(const std::string& out) {
  std::smatch m;
  if (!std::regex_search(out, m, std::regex(R"(([0-9.]+) Hz \(device clock\))"))) return -1;
  return std::stod(m[1]);
}

TEST(ArmcapCameras, ChecksTheVirtualCameraAndRecordsTheCheck) {
  const std::string oni =
      std::string(::testing::TempDir()) + "armcap-cameras-" + std::to_string(::getpid()) + ".oni";
  struct RemoveAtExit {
    std::string path;
    ~RemoveAtExit() { std::remove(path.c_str()); }
  } cleanup{oni};  // also when an ASSERT returns early
  CommandRun live = armcap("--seconds 1 --min-rate 5 --record-oni " + oni, "");
  ASSERT_EQ(live.exitCode, 0) << live.out << live.err;
  EXPECT_NE(live.out.find("[1] armcap Virtual Carmine  uri armcap-virtual://0  usb 1d27:0601"),
            std::string::npos)
      << live.out;
  EXPECT_NE(live.out.find("serial VCAM0001, 640x480, fx 570.4"), std::string::npos) << live.out;
  // Every frame has depth on an idle box; a box loaded by parallel builds may pair late.
  std::smatch withDepth;
  ASSERT_TRUE(std::regex_search(live.out, withDepth, std::regex(R"(([0-9]+)% with depth)")));
  EXPECT_GE(std::stoi(withDepth[1]), 90) << live.out;
  EXPECT_NE(live.out.find("1 of 1 camera passed"), std::string::npos) << live.out;
  // The virtual device serves 30 Hz; live, the check counts delivered frames over device
  // time, and a box saturated by parallel builds (load 20) delivered 17 Hz: --min-rate 5.
  EXPECT_GE(reportedRate(live.out), 5.0) << live.out;
  EXPECT_LE(reportedRate(live.out), 30.05) << live.out;

  CommandRun replay = armcap("--seconds 5 --uri " + oni, "");
  ASSERT_EQ(replay.exitCode, 0) << replay.out << replay.err;
  EXPECT_NE(replay.out.find("OpenNI2 recording, serial " + oni), std::string::npos) << replay.out;
  EXPECT_NE(replay.out.find("to the end of the file  OK"), std::string::npos) << replay.out;
  // Played back frame by frame, every recorded frame comes: exactly 30 Hz of device time.
  EXPECT_NEAR(reportedRate(replay.out), 30.0, 0.05) << replay.out;
}

TEST(ArmcapCameras, NoCameraIsOneErrorLineAndExitOne) {
  CommandRun none = armcap("", "unplug");
  EXPECT_EQ(none.exitCode, 1);
  EXPECT_NE(none.out.find("openni2: 0 devices"), std::string::npos) << none.out;
  std::smatch m;
  EXPECT_TRUE(std::regex_match(none.err, m,
                               std::regex("error: no depth camera found on USB \\(OpenNI2 sees 0 "
                                          "devices, libfreenect sees [0-9]+ devices\\)\n")))
      << none.err;
}

TEST(ArmcapCameras, BadArgumentsAndBusyCamera) {
  EXPECT_EQ(armcap("--seconds 0", "").exitCode, 2);
  CommandRun busy = armcap("--seconds 0.5", "busy");
  EXPECT_EQ(busy.exitCode, 1);
  EXPECT_NE(busy.out.find(
                "open failed: depth camera armcap Virtual Carmine (armcap-virtual://0) is busy"),
            std::string::npos)
      << busy.out;
  EXPECT_EQ(busy.err, "error: no camera passed the check (see above)\n");
  CommandRun listed = armcap("--list", "busy");  // listing opens nothing
  EXPECT_EQ(listed.exitCode, 0) << listed.err;
  EXPECT_EQ(listed.out.find("opened"), std::string::npos);
}

}  // namespace
