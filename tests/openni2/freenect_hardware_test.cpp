// CameraFreenect on a real Kinect for Xbox 360 (label hardware); skips with a message when
// libfreenect sees none.
#include <armcap/hal/camera_freenect.h>

#include <gtest/gtest.h>

namespace armcap::hal {
namespace {

bool kinectPresent() {
  auto list = listFreenectDevices();
  return list && !list->empty();
}

TEST(FreenectHardware, StreamsRegisteredDepthAtAboutThirtyHertz) {
  if (!kinectPresent())
    GTEST_SKIP() << "no Kinect for Xbox 360 plugged in (libfreenect sees 0 devices)";
  CameraFreenect camera;
  Status opened = camera.open();
  ASSERT_TRUE(opened) << opened.message();
  ASSERT_TRUE(camera.start());
  int frames = 0, withDepth = 0;
  double first_s = 0, last_s = 0;
  for (int i = 0; i < 90; ++i) {
    Frame f;
    ASSERT_EQ(camera.read(f, 2000), ReadStatus::Frame) << "read " << i;
    EXPECT_EQ(f.width, 640);
    EXPECT_EQ(f.colorBgr.size(), 640u * 480u * 3u);
    if (frames == 0) first_s = f.deviceTime_s;
    last_s = f.deviceTime_s;
    ++frames;
    withDepth += f.hasDepth() ? 1 : 0;
  }
  EXPECT_NEAR((frames - 1) / (last_s - first_s), 30, 5);
  EXPECT_GE(withDepth, frames * 9 / 10);
}

}  // namespace
}  // namespace armcap::hal
