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

// A camera whose behaviour the test switches at run time: frames at ~200 Hz, or lost, or
// refusing to open, or silent (a stall).
struct Script {
  std::atomic<bool> present{true};    // open() succeeds
  std::atomic<bool> streaming{true};  // read() delivers (false: Timeout)
  std::atomic<bool> lost{false};      // read() reports DeviceLost once
  std::atomic<int> opens{0};
};

class FakeCamera final : public hal::Camera {
 public:
  explicit FakeCamera(Script& script) : script_(script) { info_.backend = "fake"; }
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
    frame.number = number_++;
    frame.deviceTime_s = frame.number * 0.005;
    frame.hostMonotonic_s = monotonicSeconds();
    return hal::ReadStatus::Frame;
  }
  void stop() override {}
  void close() override {}

 private:
  Script& script_;
  hal::CameraInfo info_;
  uint64_t number_ = 0;
};

class CountingSampler final : public FrameSampler {
 public:
  SampleRow sample(const hal::Frame& frame, const hal::Camera&) override {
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
  template <typename Pred>
  bool eventually(Pred pred) {
    for (int i = 0; i < 300 && !pred(); ++i) ::usleep(10000);
    return pred();
  }
  std::vector<std::string> downs() {
    std::lock_guard<std::mutex> lock(mutex_);
    return downs_;
  }

  fs::path dir_;
  Script script_;
  std::unique_ptr<Storage> storage_;
  std::unique_ptr<SampleWriter> writer_;
  std::unique_ptr<CaptureLoop> capture_;
  std::atomic<int> ups_{0};
  std::mutex mutex_;
  std::vector<std::string> downs_;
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
  EXPECT_EQ(ups_.load(), 1);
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
