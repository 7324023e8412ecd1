// CameraRecorder: record a fake camera, replay the recording, compare pixels and timestamps.
#include <armcap/hal/camera_recorder.h>
#include <armcap/hal/camera_replay.h>

#include <cmath>
#include <filesystem>

#include "test_support.h"

namespace armcap::hal {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

RecorderOptions into(const std::string& directory) {
  RecorderOptions options;
  options.directory = directory;
  return options;
}

// A camera that makes up frames: noise images, Kinect-like jittered timestamps, every
// third frame without depth; then end of stream (or device loss).
class FakeCamera : public Camera {
 public:
  FakeCamera(int frames, bool loseDevice = false, bool accelerometer = false)
      : frames_(frames), loseDevice_(loseDevice), accelerometer_(accelerometer) {
    info_.backend = "fake";
    info_.device = "Fake RGB-D 1.0";
    info_.intrinsics = {32, 24, 30.5, 31.0, 15.5, 11.5};
    info_.depthFactor = 1000;
    info_.bodyFromCamera = std::array<double, 9>{1, 0, 0, 0, -1, 0, 0, 0, -1};
  }

  Status open() override {
    if (open_) return {ErrorCode::InvalidState, "fake already open"};
    open_ = true;
    ++opens;
    return Status::ok();
  }
  const CameraInfo& info() const override { return info_; }
  Status start() override {
    next_ = 0;
    return Status::ok();
  }
  ReadStatus read(Frame& frame, int) override {
    if (next_ >= frames_) return loseDevice_ ? ReadStatus::DeviceLost : ReadStatus::EndOfStream;
    frame = makeFrame(next_++);
    return ReadStatus::Frame;
  }
  void stop() override {}
  void close() override { open_ = false; }

  /// Frame i exactly as read() gives it. Timestamps are whole microseconds, as the
  /// recording stores them, so that the round trip is exact.
  Frame makeFrame(int i) const {
    Frame f;
    f.number = static_cast<uint64_t>(i);
    const double jitter_s = ((i * 7919) % 11 - 5) * 0.001;
    f.deviceTime_s = std::round((1700000000.0 + i / 30.0 + jitter_s) * 1e6) / 1e6;
    f.width = info_.intrinsics.width;
    f.height = info_.intrinsics.height;
    f.depthFactor = info_.depthFactor;
    f.colorBgr = test::noiseBgr(f.width, f.height, 100 + i);
    if (i % 3 != 2) f.depth = test::noiseDepth(f.width, f.height, 200 + i);
    // A Kinect v1's accelerometer: the camera pitched up 20 deg, the reading wandering by a
    // few tenths of a degree (6 decimals, as gravity.txt keeps them); none every fifth frame.
    if (accelerometer_ && i % 5 != 4) {
      const double pitch = 0.349 + 0.004 * ((i * 31) % 7 - 3);
      f.gravity_C = std::array<double, 3>{std::round(0.01 * (i % 3 - 1) * 1e6) / 1e6,
                                          std::round(std::cos(pitch) * 1e6) / 1e6,
                                          std::round(-std::sin(pitch) * 1e6) / 1e6};
    }
    f.hostMonotonic_s = monotonicNow_s();
    return f;
  }

  int opens = 0;

 private:
  CameraInfo info_;
  int frames_;
  bool loseDevice_;
  bool accelerometer_;
  int next_ = 0;
  bool open_ = false;
};

TEST(Recorder, ReplayGivesBackExactlyWhatWasPassedOn) {
  TempDir dir;
  const std::string session = dir / "session";
  FakeCamera fake(30);
  SubjectInfo subject;
  subject.side = "left";
  subject.upperArmLength_m = 0.29;
  RecorderOptions options = into(session);
  options.subject = subject;
  CameraRecorder recorder(fake, options);
  ASSERT_TRUE(recorder.open()) << recorder.lastError().message();
  EXPECT_EQ(recorder.info().device, "Fake RGB-D 1.0");
  ASSERT_TRUE(recorder.start());
  std::vector<Frame> passedOn;
  Frame frame;
  ReadStatus status;
  while ((status = recorder.read(frame, 100)) == ReadStatus::Frame) passedOn.push_back(frame);
  EXPECT_EQ(status, ReadStatus::EndOfStream);  // passes through unchanged
  recorder.close();
  ASSERT_EQ(passedOn.size(), 30u);
  EXPECT_EQ(recorder.framesRecorded(), 30u);
  for (int i = 0; i < 30; ++i) {  // the decorator changes nothing it passes on
    const Frame expected = fake.makeFrame(i);
    EXPECT_EQ(passedOn[i].colorBgr, expected.colorBgr);
    EXPECT_EQ(passedOn[i].deviceTime_s, expected.deviceTime_s);
  }

  CameraReplay replay({session});
  ASSERT_TRUE(replay.open()) << replay.lastError().message();
  EXPECT_EQ(replay.info().device, "Fake RGB-D 1.0");
  EXPECT_EQ(replay.info().intrinsics.width, 32);
  EXPECT_EQ(replay.info().intrinsics.fy, 31.0);
  EXPECT_EQ(replay.info().depthFactor, 1000);
  ASSERT_TRUE(replay.info().bodyFromCamera.has_value());
  EXPECT_EQ((*replay.info().bodyFromCamera)[4], -1);
  ASSERT_TRUE(replay.recording().subject.has_value());
  EXPECT_EQ(replay.recording().subject->side, "left");
  EXPECT_EQ(*replay.recording().subject->upperArmLength_m, 0.29);
  EXPECT_EQ(replay.frameCount(), 30u);
  EXPECT_EQ(replay.pairedFrameCount(), 20u);  // every third frame had no depth
  ASSERT_TRUE(replay.start());
  for (int i = 0; i < 30; ++i) {
    ASSERT_EQ(replay.read(frame, 0), ReadStatus::Frame) << replay.lastError().message();
    const Frame& original = passedOn[i];
    EXPECT_EQ(frame.deviceTime_s, original.deviceTime_s) << i;  // exact, not near
    EXPECT_EQ(frame.width, original.width);
    EXPECT_EQ(frame.height, original.height);
    EXPECT_TRUE(frame.colorBgr == original.colorBgr) << "colour pixels differ in frame " << i;
    EXPECT_EQ(frame.hasDepth(), original.hasDepth()) << i;
    EXPECT_TRUE(frame.depth == original.depth) << "depth values differ in frame " << i;
  }
  EXPECT_EQ(replay.read(frame, 0), ReadStatus::EndOfStream);
}

// gravity.txt: a camera with an accelerometer has each reading kept beside its colour frame
// and replayed with it; a frame without one replays without one, and so does every frame
// of a recording without gravity.txt (the ReplayGivesBack... recording above).
TEST(Recorder, AccelerometerReadingsComeBackWithTheirFrames) {
  TempDir dir;
  const std::string session = dir / "session";
  FakeCamera fake(20, false, true);
  CameraRecorder recorder(fake, into(session));
  ASSERT_TRUE(recorder.open()) << recorder.lastError().message();
  ASSERT_TRUE(recorder.start());
  Frame frame;
  while (recorder.read(frame, 100) == ReadStatus::Frame) {
  }
  recorder.close();
  ASSERT_TRUE(fs::exists(fs::path(session) / "gravity.txt"));

  CameraReplay replay({session});
  ASSERT_TRUE(replay.open()) << replay.lastError().message();
  EXPECT_EQ(replay.recording().gravity.size(), 16u);
  ASSERT_TRUE(replay.start());
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(replay.read(frame, 0), ReadStatus::Frame) << replay.lastError().message();
    const Frame expected = fake.makeFrame(i);
    ASSERT_EQ(frame.gravity_C.has_value(), expected.gravity_C.has_value()) << i;
    if (!expected.gravity_C) continue;
    // Normalised on reading: the written vector's direction, to its 6 decimals.
    const std::array<double, 3>& g = *expected.gravity_C;
    const double n = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR((*frame.gravity_C)[k], g[k] / n, 2e-6) << i;
  }

  TempDir plain;
  FakeCamera without(3);
  CameraRecorder plainRecorder(without, into(plain / "session"));
  ASSERT_TRUE(plainRecorder.open());
  ASSERT_TRUE(plainRecorder.start());
  while (plainRecorder.read(frame, 100) == ReadStatus::Frame) {
  }
  plainRecorder.close();
  EXPECT_FALSE(fs::exists(fs::path(plain / "session") / "gravity.txt"));
  CameraReplay plainReplay({plain / "session"});
  ASSERT_TRUE(plainReplay.open());
  ASSERT_TRUE(plainReplay.start());
  frame.gravity_C = std::array<double, 3>{0, 1, 0};  // a reused frame loses its old reading
  ASSERT_EQ(plainReplay.read(frame, 0), ReadStatus::Frame);
  EXPECT_FALSE(frame.gravity_C.has_value());
}

TEST(Recorder, IndexIsOnDiskAfterEveryFrame) {
  // No close(): what a crash would leave. Every frame passed on is already listed.
  TempDir dir;
  FakeCamera fake(10);
  auto recorder = std::make_unique<CameraRecorder>(fake, into(dir / "s"));
  ASSERT_TRUE(recorder->open());
  ASSERT_TRUE(recorder->start());
  Frame frame;
  for (int i = 0; i < 4; ++i) ASSERT_EQ(recorder->read(frame, 100), ReadStatus::Frame);
  CameraReplay replay({dir / "s"});
  ASSERT_TRUE(replay.open()) << replay.lastError().message();
  EXPECT_EQ(replay.frameCount(), 4u);
  EXPECT_EQ(replay.pairedFrameCount(), 3u);  // frame 2 had no depth
}

TEST(Recorder, OwnsItsCameraAndPassesDeviceLossThrough) {
  TempDir dir;
  CameraRecorder recorder(std::make_unique<FakeCamera>(3, true), into(dir / "s"));
  ASSERT_TRUE(recorder.open());
  ASSERT_TRUE(recorder.start());
  Frame frame;
  int frames = 0;
  ReadStatus status;
  while ((status = recorder.read(frame, 100)) == ReadStatus::Frame) ++frames;
  EXPECT_EQ(frames, 3);
  EXPECT_EQ(status, ReadStatus::DeviceLost);
}

TEST(Recorder, RefusesToOverwriteARecording) {
  TempDir dir;
  FakeCamera fake(2);
  {
    CameraRecorder first(fake, into(dir / "s"));
    ASSERT_TRUE(first.open());
  }
  CameraRecorder second(fake, into(dir / "s"));
  const Status status = second.open();
  ASSERT_FALSE(status);
  EXPECT_EQ(status.message(),
            (dir / "s") + " already holds a recording (rgb.txt exists); not overwriting it");
  EXPECT_TRUE(fake.open());  // a failing open() left the inner camera closed
}

// A camera whose clock runs backwards once: the recording cannot store that.
class BackwardsCamera : public FakeCamera {
 public:
  BackwardsCamera() : FakeCamera(5) {}
  ReadStatus read(Frame& frame, int timeout_ms) override {
    const ReadStatus s = FakeCamera::read(frame, timeout_ms);
    if (s == ReadStatus::Frame && frame.number == 3) frame.deviceTime_s -= 1.0;
    return s;
  }
};

TEST(Recorder, AWriteFailureIsAnErrorAndTheRecordingStaysValid) {
  TempDir dir;
  BackwardsCamera camera;
  CameraRecorder recorder(camera, into(dir / "s"));
  ASSERT_TRUE(recorder.open());
  ASSERT_TRUE(recorder.start());
  Frame frame;
  for (int i = 0; i < 3; ++i) ASSERT_EQ(recorder.read(frame, 100), ReadStatus::Frame);
  EXPECT_EQ(recorder.read(frame, 100), ReadStatus::Error);
  EXPECT_NE(recorder.lastError().message().find("failed: depth.txt: timestamp "), std::string::npos)
      << recorder.lastError().message();
  EXPECT_EQ(recorder.read(frame, 100), ReadStatus::Error);  // stays failed
  recorder.close();
  CameraReplay replay({dir / "s"});
  ASSERT_TRUE(replay.open()) << replay.lastError().message();
  EXPECT_EQ(replay.frameCount(), 3u);
}

TEST(RecordingWriter, ChecksSizesAndRoundedTimestamps) {
  TempDir dir;
  CameraInfo camera;
  camera.intrinsics = {4, 2, 10, 10, 2, 1};
  RecordingWriter writer;
  ASSERT_TRUE(writer.open(dir / "w", camera));
  EXPECT_EQ(writer.open(dir / "w", camera).code(), ErrorCode::InvalidState);
  const std::vector<uint8_t> bgr(4 * 2 * 3, 9);
  EXPECT_EQ(writer.writeColor(1.0, 3, 2, bgr.data()).message(),
            "rgb.txt: image is 3x2, camera.json says 4x2");
  ASSERT_TRUE(writer.writeColor(1.0, 4, 2, bgr.data()));
  // 0.4 us later prints as the same 1.000000: not increasing in the file.
  EXPECT_EQ(writer.writeColor(1.0000004, 4, 2, bgr.data()).message(),
            "rgb.txt: timestamp 1.000000 s does not increase (previous 1.000000 s)");
  ASSERT_TRUE(writer.writeColor(1.000001, 4, 2, bgr.data()));
  EXPECT_EQ(writer.colorFramesWritten(), 2u);
  EXPECT_TRUE(fs::exists(dir / "w/rgb/1.000001.png"));
  ASSERT_TRUE(writer.close());
  EXPECT_EQ(writer.writeColor(2.0, 4, 2, bgr.data()).code(), ErrorCode::InvalidState);
  EXPECT_EQ(test::readText(dir / "w/rgb.txt"),
            "# colour images written by armcap\n# timestamp filename\n"
            "1.000000 rgb/1.000000.png\n1.000001 rgb/1.000001.png\n");
}

}  // namespace
}  // namespace armcap::hal
