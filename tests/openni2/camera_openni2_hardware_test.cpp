// CameraOpenNI2 on a real PrimeSense / Asus device through the system OpenNI2 and its stock
// drivers; skips with a message when none is plugged in (label hardware).
#include <armcap/hal/camera_openni2.h>

#include <gtest/gtest.h>

#include <algorithm>

namespace armcap::hal {
namespace {

TEST(OpenNI2Hardware, StreamsRegisteredDepthAtAboutThirtyHertz) {
  auto list = listOpenNI2Devices();
  ASSERT_TRUE(list) << list.status().message();
  if (list->empty()) GTEST_SKIP() << "no OpenNI2 depth camera plugged in (OpenNI2 sees 0 devices)";

  CameraOpenNI2 camera;
  Status opened = camera.open();
  ASSERT_TRUE(opened) << opened.message();
  EXPECT_TRUE(camera.diagnostics().registrationActive);
  ASSERT_TRUE(camera.start());
  int frames = 0, withDepth = 0;
  double first_s = 0, last_s = 0;
  for (int i = 0; i < 90; ++i) {
    Frame f;
    const ReadStatus st = camera.read(f, 2000);
    ASSERT_EQ(st, ReadStatus::Frame) << "read " << i;
    if (frames == 0) first_s = f.deviceTime_s;
    last_s = f.deviceTime_s;
    ++frames;
    if (f.hasDepth()) {
      ++withDepth;
      // Some of the scene is in range (0 = no measurement).
      EXPECT_GT(std::count_if(f.depth.begin(), f.depth.end(), [](uint16_t d) { return d > 0; }), 0);
    }
  }
  const double rate_Hz = (frames - 1) / (last_s - first_s);
  EXPECT_NEAR(rate_Hz, 30, 5) << "device timestamps say " << rate_Hz << " Hz";
  EXPECT_GE(withDepth, frames * 9 / 10) << "too many colour frames without depth";
}

}  // namespace
}  // namespace armcap::hal
