// CameraSim: the Camera lifecycle, end of stream and looping, repeatability, fault injection.
#include <armcap/hal/camera_sim.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include <unistd.h>

namespace {

using namespace armcap::hal;

// A ball swinging left and right in front of a wall: 2 s a pass.
class SwingScene : public SimScene {
 public:
  SimSnapshot snapshotAt(double t) const override {
    SimSnapshot s;
    s.planes.push_back({{0, 0, 2.0}, {0, 0, -1}, {0.6, 0.6, 0.6}, 0});
    SimEllipsoid ball;
    ball.centre = {0.3 * std::sin(3.14159 * t), 0, 1.2};
    ball.semiAxes_m = {0.1, 0.1, 0.1};
    s.ellipsoids.push_back(ball);
    return s;
  }
  double duration_s() const override { return 2.0; }
  std::optional<std::array<double, 9>> bodyFromCamera() const override {
    return std::array<double, 9>{1, 0, 0, 0, -1, 0, 0, 0, -1};
  }
};

CameraSimSettings settings() {
  CameraSimSettings s;
  s.scene = std::make_shared<SwingScene>();
  s.seed = 5;
  return s;
}

TEST(CameraSim, FollowsTheCameraLifecycle) {
  CameraSim camera(settings());
  Frame f;
  EXPECT_EQ(camera.start().code(), ErrorCode::InvalidState);
  EXPECT_EQ(camera.read(f, 10), ReadStatus::Error);
  ASSERT_TRUE(camera.open());
  EXPECT_EQ(camera.open().code(), ErrorCode::InvalidState);
  EXPECT_EQ(camera.info().backend, "sim");
  EXPECT_EQ(camera.info().depthFactor, 1000);
  ASSERT_TRUE(camera.info().bodyFromCamera.has_value());
  ASSERT_TRUE(camera.start());
  ASSERT_EQ(camera.read(f, 100), ReadStatus::Frame);
  EXPECT_EQ(f.number, 0u);
  EXPECT_EQ(f.deviceTime_s, 0.0);
  EXPECT_EQ(f.colorBgr.size(), 640u * 480 * 3);
  EXPECT_TRUE(f.hasDepth());
  camera.stop();
  camera.stop();
  camera.close();
  camera.close();
  ASSERT_TRUE(camera.open());  // a closed camera opens again
}

TEST(CameraSim, EndsAfterOnePassOrLoopsWithTimeGoingOn) {
  CameraSim once(settings());
  ASSERT_TRUE(once.open() && once.start());
  Frame f;
  int frames = 0;
  double last = -1;
  while (once.read(f, 100) == ReadStatus::Frame) {
    EXPECT_GT(f.deviceTime_s, last);
    last = f.deviceTime_s;
    ++frames;
  }
  EXPECT_LE(last, 2.0);
  EXPECT_NEAR(frames, 2.0 * 28.5, 6);  // 30 Hz less 5% dropped frames
  EXPECT_EQ(once.read(f, 100), ReadStatus::EndOfStream);

  CameraSimSettings s = settings();
  s.loop = true;
  s.duration_s = 5.0;
  CameraSim looping(s);
  ASSERT_TRUE(looping.open() && looping.start());
  double maxScene = 0;
  while (looping.read(f, 100) == ReadStatus::Frame) {
    last = f.deviceTime_s;
    maxScene = std::max(maxScene, looping.lastSceneTime_s());
  }
  EXPECT_GT(last, 4.8);
  EXPECT_LE(maxScene, 2.0);
}

TEST(CameraSim, SameSeedSameBytes) {
  CameraSim a(settings()), b(settings());
  CameraSimSettings other = settings();
  other.seed = 6;
  CameraSim c(other);
  for (CameraSim* cam : {&a, &b, &c}) ASSERT_TRUE(cam->open() && cam->start());
  Frame fa, fb, fc;
  for (int i = 0; i < 8; ++i) {
    ASSERT_EQ(a.read(fa, 100), ReadStatus::Frame);
    ASSERT_EQ(b.read(fb, 100), ReadStatus::Frame);
    ASSERT_EQ(c.read(fc, 100), ReadStatus::Frame);
    EXPECT_EQ(fa.deviceTime_s, fb.deviceTime_s);
    EXPECT_EQ(fa.colorBgr, fb.colorBgr);
    EXPECT_EQ(fa.depth, fb.depth);
    EXPECT_NE(fa.depth, fc.depth);
  }
}

TEST(CameraSim, RealTimePacesFramesAtTheirTimestamps) {
  CameraSimSettings s = settings();
  s.realtime = true;
  s.effects = SimEffects::ideal();
  CameraSim camera(s);
  ASSERT_TRUE(camera.open());
  const double t0 = monotonicNow_s();
  ASSERT_TRUE(camera.start());
  Frame f;
  for (int i = 0; i < 10; ++i) ASSERT_EQ(camera.read(f, 200), ReadStatus::Frame);
  // Frame 9 is due 0.3 s after start() at exactly 30 Hz (generous upper bound: CI load).
  EXPECT_GT(monotonicNow_s() - t0, 0.295);
  EXPECT_LT(monotonicNow_s() - t0, 1.5);
  // A host too slow to keep up loses frames, as with a real Kinect: the timestamps stay on
  // the 30 Hz grid and the 10th delivered frame is at least the 10th slot.
  EXPECT_GE(f.deviceTime_s, 9 / 30.0 - 1e-9);
  EXPECT_NEAR(std::remainder(f.deviceTime_s * 30.0, 1.0), 0.0, 1e-6);
  EXPECT_EQ(camera.read(f, 0), ReadStatus::Timeout);  // next one is not due yet
}

class ControlFifo : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (std::filesystem::temp_directory_path() /
             ("armcap_sim_control_" + std::to_string(getpid())))
                .string();
    std::filesystem::remove(path_);
  }
  void TearDown() override { std::filesystem::remove(path_); }
  void send(const std::string& line) {
    std::ofstream out(path_);
    out << line << "\n";
  }
  std::string path_;
};

TEST_F(ControlFifo, UnplugLosesTheDeviceUntilReplug) {
  CameraSimSettings s = settings();
  s.controlFifo = path_;
  CameraSim camera(s);
  ASSERT_TRUE(camera.open());  // creates the FIFO
  ASSERT_TRUE(std::filesystem::is_fifo(path_));
  ASSERT_TRUE(camera.start());
  Frame f;
  ASSERT_EQ(camera.read(f, 100), ReadStatus::Frame);
  send("unplug");
  EXPECT_EQ(camera.read(f, 100), ReadStatus::DeviceLost);
  EXPECT_EQ(camera.lastError().code(), ErrorCode::DeviceLost);
  camera.close();
  const Status again = camera.open();
  EXPECT_EQ(again.code(), ErrorCode::NotFound);
  EXPECT_EQ(again.message(), "simulated camera unplugged");
  send("replug");
  ASSERT_TRUE(camera.open());
  ASSERT_TRUE(camera.start());
  EXPECT_EQ(camera.read(f, 100), ReadStatus::Frame);
}

TEST_F(ControlFifo, StallDelaysFramesAndLeavesAGapInTheDeviceClock) {
  CameraSimSettings s = settings();
  s.controlFifo = path_;
  s.effects = SimEffects::ideal();
  CameraSim camera(s);
  ASSERT_TRUE(camera.open() && camera.start());
  Frame f;
  ASSERT_EQ(camera.read(f, 100), ReadStatus::Frame);
  const double before = f.deviceTime_s;
  send("stall 0.4");
  const double t0 = monotonicNow_s();
  EXPECT_EQ(camera.read(f, 100), ReadStatus::Timeout);
  ReadStatus status;
  while ((status = camera.read(f, 100)) == ReadStatus::Timeout) {
  }
  ASSERT_EQ(status, ReadStatus::Frame);
  EXPECT_GE(monotonicNow_s() - t0, 0.39);
  EXPECT_GE(f.deviceTime_s - before, 0.4);
  send("dance");  // unknown commands change nothing but are reported
  EXPECT_EQ(camera.read(f, 100), ReadStatus::Frame);
  EXPECT_NE(camera.lastError().message().find("unknown command 'dance'"), std::string::npos);
}

TEST(CameraSim, RejectsMissingSceneAndBadIntrinsics) {
  CameraSim none(CameraSimSettings{});
  EXPECT_EQ(none.open().code(), ErrorCode::InvalidArgument);
  CameraSimSettings s = settings();
  s.intrinsics.fx = 0;
  CameraSim bad(s);
  EXPECT_EQ(bad.open().code(), ErrorCode::InvalidArgument);
}

}  // namespace
