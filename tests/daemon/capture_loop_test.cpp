// Tests of the capture thread with a scripted fake camera: reconnects, stalls, session edges.
#include <armcap/daemon/capture_loop.h>
#include <armcap/daemon/event_loop.h>
#include <armcap/daemon/sample_writer.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

using namespace armcap::daemon;
namespace hal = armcap::hal;
namespace fs = std::filesystem;

namespace {

// A camera whose behaviour the test switches at run time: 64x48 frames at ~200 Hz with depth
// of a wall at 1.5 m, or lost, or refusing to open, or silent (a stall), or sending bad
// frames.
struct Script {
  std::atomic<bool> present{true};    // open() succeeds
  std::atomic<bool> streaming{true};  // read() delivers (false: Timeout)
  std::atomic<bool> lost{false};      // read() reports DeviceLost once
  std::atomic<int> wrongSize{0};      // the next N frames are 32x24 (the camera says 64x48)
  std::atomic<int> garbage{0};        // the next N frames have 0xFFFF for depth
  std::atomic<int> opens{0};
};

constexpr int kWidth = 64, kHeight = 48;

class FakeCamera final : public hal::Camera {
 public:
  explicit FakeCamera(Script& script) : script_(script) {
    info_.backend = "fake";
    info_.intrinsics = {kWidth, kHeight, 60, 60, 31.5, 23.5};
  }
  hal::Status open() override {
    ++script_.opens;
    if (!script_.present) return {hal::ErrorCode::NotFound, "fake camera unplugged"};
    return {};
  }
  const hal::CameraInfo& info() const override { return info_; }
  hal::Status start() override {
    number_ = 0;
    return {};
  }
  hal::ReadStatus read(hal::Frame& frame, int timeout_ms) override {
    if (script_.lost.exchange(false)) return hal::ReadStatus::DeviceLost;
    if (!script_.streaming) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return hal::ReadStatus::Timeout;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const bool small = takeOne(script_.wrongSize);
    frame.width = small ? kWidth / 2 : kWidth;
    frame.height = small ? kHeight / 2 : kHeight;
    const size_t pixels = static_cast<size_t>(frame.width) * frame.height;
    frame.colorBgr.assign(3 * pixels, 128);
    frame.depth.assign(pixels, takeOne(script_.garbage) ? 0xFFFF : 1500);
    frame.number = number_++;
    frame.deviceTime_s = frame.number * 0.005;
    frame.hostMonotonic_s = monotonicSeconds();
    return hal::ReadStatus::Frame;
  }
  void stop() override {}
  void close() override {}

 private:
  static bool takeOne(std::atomic<int>& left) {
    int n = left.load();
    while (n > 0 && !left.compare_exchange_weak(n, n - 1)) {
    }
    return n > 0;
  }

  Script& script_;
  hal::CameraInfo info_;
  uint64_t number_ = 0;
};

// The thread that samples session frames: the capture thread.
std::atomic<std::thread::id> samplingThread;

class CountingSampler final : public FrameSampler {
 public:
  SampleRow sample(const hal::Frame& frame, const hal::Camera&) override {
    samplingThread = std::this_thread::get_id();
    SampleRow row;
    row.frameNumber = static_cast<int64_t>(frame.number);
    row.deviceTime_s = frame.deviceTime_s;
    return row;
  }
  std::array<double, 9> bodyFromCamera() const override { return {1, 0, 0, 0, 1, 0, 0, 0, 1}; }
};

class CaptureLoopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("armcap-capture-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    storage_ = std::make_unique<Storage>((dir_ / "armcap.db").string());
    writer_ = std::make_unique<SampleWriter>((dir_ / "armcap.db").string(), SampleWriterSettings{});
    CaptureSettings settings;
    settings.reconnectInterval_s = 0.1;
    settings.stallTimeout_s = 0.3;
    CaptureCallbacks callbacks;
    callbacks.cameraUp = [this](const hal::CameraInfo&) { ++ups_; };
    callbacks.cameraDown = [this](const std::string& reason) {
      std::lock_guard<std::mutex> lock(mutex_);
      downs_.push_back(reason);
    };
    callbacks.cameraChecked = [this](const CameraCheckResult& result) {
      std::lock_guard<std::mutex> lock(mutex_);
      checks_.push_back(result);
      checkThreads_.push_back(std::this_thread::get_id());
    };
    capture_ = std::make_unique<CaptureLoop>(
        [this]() -> hal::Result<std::unique_ptr<hal::Camera>> {
          return std::unique_ptr<hal::Camera>(std::make_unique<FakeCamera>(script_));
        },
        [](const hal::CameraInfo&) { return std::make_unique<CountingSampler>(); }, *writer_,
        settings, callbacks);
  }
  void TearDown() override {
    capture_.reset();
    writer_.reset();
    storage_.reset();
    fs::remove_all(dir_);
  }
  // Polls pred every 10 ms for up to timeout_s (generous: a loaded 2-core machine).
  template <typename Pred>
  bool eventually(Pred pred, double timeout_s = 3) {
    for (int i = 0; i < timeout_s * 100 && !pred(); ++i) ::usleep(10000);
    return pred();
  }
  std::vector<std::string> downs() {
    std::lock_guard<std::mutex> lock(mutex_);
    return downs_;
  }
  std::vector<CameraCheckResult> checks() {
    std::lock_guard<std::mutex> lock(mutex_);
    return checks_;
  }

  fs::path dir_;
  Script script_;
  std::unique_ptr<Storage> storage_;
  std::unique_ptr<SampleWriter> writer_;
  std::unique_ptr<CaptureLoop> capture_;
  std::atomic<int> ups_{0};
  std::mutex mutex_;
  std::vector<std::string> downs_;
  std::vector<CameraCheckResult> checks_;
  std::vector<std::thread::id> checkThreads_;
};

}  // namespace

TEST_F(CaptureLoopTest, NoSampleAfterEndSessionAndEveryFrameStored) {
  capture_->start();
  ASSERT_TRUE(eventually([&] { return capture_->cameraStreaming(); }));
  const int64_t session = storage_->createSession(0, "fake", 0);
  capture_->beginSession(session);
  ::usleep(200000);
  const uint64_t frames = capture_->endSession();
  writer_->flush();
  const int64_t stored = storage_->sampleCount(session);
  EXPECT_GT(frames, 10u);
  EXPECT_EQ(stored, static_cast<int64_t>(frames));
  ::usleep(100000);  // frames keep coming, but not into the closed session
  writer_->flush();
  EXPECT_EQ(storage_->sampleCount(session), stored);
  EXPECT_TRUE(capture_->healthy(monotonicSeconds()));
}

// A camera check's frames are taken by the capture thread and evaluated on the check thread
// (gravity from the depth planes takes seconds under a sanitizer): one answer per check,
// never from the thread that samples the session's frames. Recording, the depth planes are
// not measured; idle, they are.
TEST_F(CaptureLoopTest, CameraChecksAreEvaluatedOffTheCaptureThread) {
  capture_->start();
  ASSERT_TRUE(eventually([&] { return capture_->cameraStreaming(); }));
  const int64_t session = storage_->createSession(0, "fake", 0);
  capture_->beginSession(session);
  const uint64_t first = capture_->beginCameraCheck(nullptr, 3);
  ASSERT_TRUE(eventually([&] { return checks().size() == 1; }));
  const uint64_t frames = capture_->endSession();
  EXPECT_GT(frames, 0u);
  const uint64_t second = capture_->beginCameraCheck(nullptr, 3);
  ASSERT_TRUE(eventually([&] { return checks().size() == 2; }, 10));
  ::usleep(100000);
  ASSERT_EQ(checks().size(), 2u);  // one answer per request, with its id
  EXPECT_EQ(checks()[0].id, first);
  EXPECT_EQ(checks()[1].id, second);
  EXPECT_NE(first, second);
  EXPECT_EQ(checks()[0].rotation.reason, "no reference");
  EXPECT_EQ(checks()[0].gravity.estimate.reason,
            "gravity from the depth planes is not measured while recording");
  EXPECT_NE(checks()[1].gravity.estimate.reason, checks()[0].gravity.estimate.reason);
  std::lock_guard<std::mutex> lock(mutex_);
  EXPECT_NE(checkThreads_[0], samplingThread.load());
  EXPECT_EQ(checkThreads_[1], checkThreads_[0]);
}

// A session begun and ended before the capture thread took it had no frame (not the count
// of the session before).
TEST_F(CaptureLoopTest, ASessionEndedBeforeItsFirstFrameCountsNone) {
  capture_->start();
  ASSERT_TRUE(eventually([&] { return capture_->cameraStreaming(); }));
  capture_->beginSession(storage_->createSession(0, "fake", 0));
  ::usleep(100000);
  ASSERT_GT(capture_->endSession(), 0u);
  script_.streaming = false;  // read() now waits its timeout: the begin below is seen late
  ::usleep(150000);
  capture_->beginSession(storage_->createSession(0, "fake", 0));
  EXPECT_EQ(capture_->endSession(), 0u);
}

TEST_F(CaptureLoopTest, MissingAtStartThenPluggedIn) {
  script_.present = false;
  capture_->start();
  ASSERT_TRUE(eventually([&] { return !downs().empty(); }));
  EXPECT_EQ(downs()[0], "fake camera unplugged");
  ::usleep(350000);  // several retries, each failing the same way: reported once
  EXPECT_GE(script_.opens.load(), 3);
  EXPECT_EQ(downs().size(), 1u);
  script_.present = true;
  ASSERT_TRUE(eventually([&] { return capture_->cameraStreaming(); }));
  ASSERT_TRUE(eventually([&] { return ups_.load() == 1; }));  // once its first frame arrives
  EXPECT_EQ(downs().size(), 1u);
}

// Caught in the fault tests: a camera that opens but sends nothing (a stall) used to be
// reported up at every reconnect, flipping the box from fault to idle every few seconds.
TEST_F(CaptureLoopTest, CameraIsUpOnlyOnceAFrameArrives) {
  script_.streaming = false;
  capture_->start();
  ASSERT_TRUE(eventually([&] { return capture_->cameraStreaming(); }));
  ::usleep(200000);  // open and started, but no frame yet
  EXPECT_EQ(ups_.load(), 0);
  script_.streaming = true;
  ASSERT_TRUE(eventually([&] { return ups_.load() == 1; }));
}

// A camera that opens and stalls, again and again (reconnects at once after each 0.3 s
// stall): one down with the stall's reason, no up, until frames come.
TEST_F(CaptureLoopTest, ACameraThatKeepsStallingIsDownOnce) {
  script_.streaming = false;
  capture_->start();
  ASSERT_TRUE(eventually([&] { return script_.opens.load() >= 4; }, 10));  // >= 3 stalls
  ASSERT_EQ(downs().size(), 1u);
  EXPECT_EQ(downs()[0], "camera stalled: no frame for 0.3 s");
  EXPECT_EQ(ups_.load(), 0);
  script_.streaming = true;
  ASSERT_TRUE(eventually([&] { return ups_.load() == 1; }));
  EXPECT_EQ(downs().size(), 1u);
}

TEST_F(CaptureLoopTest, DeviceLostIsReportedOnceAndReconnects) {
  capture_->start();
  ASSERT_TRUE(eventually([&] { return capture_->cameraStreaming(); }));
  script_.present = false;
  script_.lost = true;
  ASSERT_TRUE(eventually([&] { return !capture_->cameraStreaming(); }));
  ::usleep(300000);
  ASSERT_EQ(downs().size(), 1u);  // the failing reopens do not repeat it
  EXPECT_EQ(downs()[0], "camera lost");
  script_.present = true;
  ASSERT_TRUE(eventually([&] { return ups_.load() == 2; }));
  EXPECT_EQ(capture_->stats().reconnects, 1u);
}

TEST_F(CaptureLoopTest, StallBeyondTheTimeoutIsACameraLoss) {
  capture_->start();
  ASSERT_TRUE(eventually([&] { return capture_->cameraStreaming(); }));
  script_.streaming = false;
  ASSERT_TRUE(eventually([&] { return !downs().empty(); }));
  EXPECT_EQ(downs()[0].rfind("camera stalled: no frame for", 0), 0u) << downs()[0];
  script_.streaming = true;
  ASSERT_TRUE(eventually([&] { return ups_.load() == 2; }));
}

// A few frames of the wrong size are dropped and counted, not sampled (the tracker would
// read outside their buffers) and not a camera loss: the session goes on.
TEST_F(CaptureLoopTest, WrongSizeFramesAreDroppedAndCounted) {
  capture_->start();
  ASSERT_TRUE(eventually([&] { return ups_.load() == 1; }));
  const int64_t session = storage_->createSession(0, "fake", 0);
  capture_->beginSession(session);
  // Sampled frames before and after the wrong ones (counted, not timed: a loaded machine).
  ASSERT_TRUE(eventually([&] { return capture_->stats().sessionFrames >= 6; }));
  script_.wrongSize = 7;
  ASSERT_TRUE(eventually([&] { return script_.wrongSize.load() == 0; }));
  const uint64_t before = capture_->stats().sessionFrames;
  ASSERT_TRUE(eventually([&] { return capture_->stats().sessionFrames >= before + 6; }));
  const uint64_t frames = capture_->endSession();
  writer_->flush();
  EXPECT_EQ(capture_->stats().framesWrongSize, 7u);
  EXPECT_EQ(storage_->sampleCount(session), static_cast<int64_t>(frames));
  // The dropped frames are the gaps in the stored frame numbers.
  const std::vector<SampleRow> rows = storage_->samples(session);
  ASSERT_GT(rows.size(), 10u);
  int64_t missing = 0;
  for (size_t i = 1; i < rows.size(); ++i)
    missing += rows[i].frameNumber - rows[i - 1].frameNumber - 1;
  EXPECT_EQ(missing, 7);
  EXPECT_TRUE(downs().empty());
  EXPECT_EQ(ups_.load(), 1);
}

// Noise for depth is sampled (the pipeline leaves the 3D positions missing) and counted.
TEST_F(CaptureLoopTest, GarbageDepthFramesAreSampledAndCounted) {
  capture_->start();
  ASSERT_TRUE(eventually([&] { return ups_.load() == 1; }));
  const int64_t session = storage_->createSession(0, "fake", 0);
  capture_->beginSession(session);
  script_.garbage = 5;
  ASSERT_TRUE(eventually([&] { return script_.garbage.load() == 0; }));
  ::usleep(50000);
  const uint64_t frames = capture_->endSession();
  writer_->flush();
  EXPECT_EQ(capture_->stats().framesGarbageDepth, 5u);
  EXPECT_EQ(capture_->stats().framesWrongSize, 0u);
  EXPECT_EQ(storage_->sampleCount(session), static_cast<int64_t>(frames));
  EXPECT_TRUE(downs().empty());
}

// Bad frames for longer than the stall timeout are a camera loss like a stall, said once
// over the reconnects that follow; the first good frame brings the camera back.
TEST_F(CaptureLoopTest, BadFramesBeyondTheStallTimeoutAreACameraLoss) {
  capture_->start();
  ASSERT_TRUE(eventually([&] { return ups_.load() == 1; }));
  const int opensBefore = script_.opens.load();
  script_.wrongSize = 1000000;
  ASSERT_TRUE(eventually([&] { return script_.opens.load() >= opensBefore + 3; }, 10));
  ASSERT_EQ(downs().size(), 1u);
  EXPECT_EQ(downs()[0],
            "camera frames unusable for 0.3 s: size differs from the camera's intrinsics");
  EXPECT_EQ(ups_.load(), 1);
  script_.wrongSize = 0;
  ASSERT_TRUE(eventually([&] { return ups_.load() == 2; }));
  EXPECT_EQ(downs().size(), 1u);
}
