// Bad frames from the simulated Kinect ('badsize', 'garbage' on its control FIFO) against the
// daemon's frame check and marker pipeline: wrong sizes are caught before tracking, noise for
// depth gives no 3D position instead of one metres away, and real Kinect depth is never
// taken for noise.
#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/marker_pipeline.h>
#include <armcap/hal/camera_sim.h>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

namespace {

using namespace armcap;
namespace fs = std::filesystem;

const std::string kData = ARMCAP_TEST_DATA_DIR;

// Two protocol cameras with the same settings (so the same bytes, frame by frame); the
// second takes commands on a control FIFO.
class SpoiledProtocolFrames : public ::testing::Test {
 protected:
  void SetUp() override {
    fifo_ = (fs::temp_directory_path() / ("armcap_spoiled_" + std::to_string(::getpid()))).string();
    fs::remove(fifo_);
    daemon::CameraSettings s;
    s.backend = "sim";
    s.realtime = false;
    auto plain = daemon::makeCamera(s);
    s.sim.controlFifo = fifo_;
    auto spoiled = daemon::makeCamera(s);
    ASSERT_TRUE(plain && spoiled);
    plain_ = std::move(plain.value());
    spoiled_ = std::move(spoiled.value());
    ASSERT_TRUE(plain_->open() && plain_->start());
    ASSERT_TRUE(spoiled_->open() && spoiled_->start());
  }
  void TearDown() override { fs::remove(fifo_); }
  void send(const std::string& line) {
    std::ofstream out(fifo_);
    out << line << "\n";
  }
  void readBoth() {
    ASSERT_EQ(plain_->read(reference_, 100), hal::ReadStatus::Frame);
    ASSERT_EQ(spoiled_->read(frame_, 100), hal::ReadStatus::Frame);
  }
  std::string fifo_;
  std::unique_ptr<hal::Camera> plain_, spoiled_;
  hal::Frame reference_, frame_;
};

TEST_F(SpoiledProtocolFrames, WrongSizesAreCaughtBeforeTracking) {
  daemon::MarkerPipeline pipeline(spoiled_->info(), {});
  readBoth();
  EXPECT_TRUE(daemon::checkFrame(frame_, spoiled_->info().intrinsics).usable());
  pipeline.process(frame_);
  send("badsize 3");
  const char* const expected[3] = {"frame 1 is 320x240, the camera says 640x480",
                                   "frame 2: depth image has 76800 pixels, 640x480 needs 307200",
                                   "frame 3: colour image has 919680 bytes, 640x480 needs 921600"};
  for (const char* detail : expected) {
    readBoth();
    const daemon::FrameCheck check = daemon::checkFrame(frame_, spoiled_->info().intrinsics);
    EXPECT_EQ(check.fault, daemon::FrameFault::WrongSize);
    EXPECT_EQ(check.detail, detail);
    EXPECT_THROW(pipeline.process(frame_), std::invalid_argument);
  }
  readBoth();
  EXPECT_TRUE(daemon::checkFrame(frame_, spoiled_->info().intrinsics).usable());
  EXPECT_NO_THROW(pipeline.process(frame_));
  EXPECT_EQ(pipeline.summary().frames, 2u);  // the refused frames left no trace
}

// Without the check, random depth reaches the lifting's median fallback: the markers got
// positions anywhere in 0.3-8 m. Expected: the image positions as in the clean twin, no 3D
// position at all, and the frames after it lifted as before.
TEST_F(SpoiledProtocolFrames, NoiseForDepthGivesNoPositionNotAWrongOne) {
  daemon::MarkerPipeline plain(plain_->info(), {}), spoiled(spoiled_->info(), {});
  for (int i = 0; i < 10; ++i) {  // let the tracker find the markers
    readBoth();
    plain.process(reference_);
    spoiled.process(frame_);
  }
  const int kGarbage = 12;
  send("garbage " + std::to_string(kGarbage / 2));
  int lifted = 0;
  for (int i = 0; i < kGarbage; ++i) {
    if (i == kGarbage / 2) send("garbage " + std::to_string(kGarbage / 2) + " saturated");
    readBoth();
    const daemon::FrameCheck check = daemon::checkFrame(frame_, spoiled_->info().intrinsics);
    EXPECT_EQ(check.fault, daemon::FrameFault::GarbageDepth) << i;
    EXPECT_GT(check.depthNoiseFraction, 0.85) << i;
    const daemon::MarkerSample want = plain.process(reference_);
    const daemon::MarkerSample got = spoiled.process(frame_);
    for (int m = 0; m < 3; ++m) {
      EXPECT_EQ(got.state[m], want.state[m]);
      if (want.state[m] != algo::MarkerState::Lost) {
        EXPECT_EQ(got.centre_px[m].u, want.centre_px[m].u);
        EXPECT_EQ(got.centre_px[m].v, want.centre_px[m].v);
      }
      EXPECT_TRUE(algo::isMissing(got.camera_m[m])) << "frame " << i << " marker " << m;
      lifted += !algo::isMissing(want.camera_m[m]);
    }
  }
  EXPECT_GT(lifted, 2 * kGarbage);  // the clean twin did lift most of them
  readBoth();
  const daemon::MarkerSample want = plain.process(reference_);
  const daemon::MarkerSample got = spoiled.process(frame_);
  for (int m = 0; m < 3; ++m) {
    EXPECT_EQ(algo::isMissing(got.camera_m[m]), algo::isMissing(want.camera_m[m]));
    if (!algo::isMissing(want.camera_m[m])) EXPECT_EQ(got.camera_m[m].z, want.camera_m[m].z);
  }
  EXPECT_EQ(spoiled.summary().framesGarbageDepth, static_cast<size_t>(kGarbage));
  EXPECT_EQ(plain.summary().framesGarbageDepth, 0u);
  EXPECT_EQ(spoiled.summary().framesWithDepth, plain.summary().framesWithDepth - kGarbage);
}

// The simulated Kinect with every flaw on, over a protocol's first 10 s: never noise.
TEST_F(SpoiledProtocolFrames, SimulatedDepthIsNeverNoise) {
  double worst = 0;
  std::vector<double> took_us;  // for the record, not asserted (the capture thread pays it)
  for (int i = 0; i < 300; ++i) {
    ASSERT_EQ(plain_->read(reference_, 100), hal::ReadStatus::Frame);
    const auto start = std::chrono::steady_clock::now();
    const daemon::FrameCheck check = daemon::checkFrame(reference_, plain_->info().intrinsics);
    took_us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
            .count());
    ASSERT_TRUE(check.usable()) << check.detail;
    worst = std::max(worst, check.depthNoiseFraction);
  }
  std::nth_element(took_us.begin(), took_us.begin() + took_us.size() / 2, took_us.end());
  std::printf(
      "simulated depth: at most %.1f %% of grid pixels implausible; checkFrame median "
      "%.1f us\n",
      100 * worst, took_us[took_us.size() / 2]);
  EXPECT_LT(worst, 0.25);
}

// Real depth frames (tests/data: Kinect v1 from PCL, a PrimeSense TUM frame at 5000 units a
// metre, an Azure Kinect frame): each well below the 50 % that makes noise.
TEST(FrameCheck, RealDepthFramesAreNotNoise) {
  struct Real {
    std::string path;
    double unitsPerMetre;
  };
  std::vector<Real> frames = {{"/pcl-kinect-frames/five_people_depth_mm.png", 1000},
                              {"/pcl-kinect-frames/person_depth_mm.png", 1000},
                              {"/tum-frame/TUM_depth.png", 5000},
                              {"/azure-kinect-frame/depth_640x576_mm.png", 1000}};
  for (const auto& entry : fs::directory_iterator(kData + "/pcl-kinect-frames/grabber_sequence"))
    if (entry.path().string().find("_depth.png") != std::string::npos)
      frames.push_back({entry.path().string().substr(kData.size()), 1000});
  ASSERT_EQ(frames.size(), 7u);
  for (const Real& real : frames) {
    const cv::Mat depth = cv::imread(kData + real.path, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(depth.empty()) << real.path;
    ASSERT_EQ(depth.type(), CV_16UC1) << real.path;
    hal::Frame frame;
    frame.width = depth.cols;
    frame.height = depth.rows;
    frame.depthFactor = real.unitsPerMetre;
    frame.colorBgr.assign(3 * depth.total(), 0);
    frame.depth.assign(depth.ptr<uint16_t>(), depth.ptr<uint16_t>() + depth.total());
    const hal::Intrinsics size{depth.cols, depth.rows,       525,
                               525,        depth.cols / 2.0, depth.rows / 2.0};
    const daemon::FrameCheck check = daemon::checkFrame(frame, size);
    std::printf("%-55s %5.1f %% implausible\n", real.path.c_str(), 100 * check.depthNoiseFraction);
    EXPECT_TRUE(check.usable()) << real.path << ": " << check.detail;
    EXPECT_LT(check.depthNoiseFraction, 0.25) << real.path;
  }
}

}  // namespace
