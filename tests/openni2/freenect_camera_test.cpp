// CameraFreenect against the real libfreenect and libusb on this box with no Kinect plugged
// in: the errors a person sees (label system). freenect_hardware_test.cpp streams from one.
#include <armcap/hal/camera_freenect.h>

#include <gtest/gtest.h>

namespace armcap::hal {
namespace {

bool kinectPresent() {
  auto list = listFreenectDevices();
  return list && !list->empty();
}

TEST(FreenectNoDevice, OpenSaysNoKinectAndStaysClosed) {
  if (kinectPresent())
    GTEST_SKIP() << "a Kinect is plugged in; the no-device path is not reachable";
  auto list = listFreenectDevices();
  ASSERT_TRUE(list) << list.status().message();
  EXPECT_TRUE(list->empty());
  CameraFreenect camera;
  Status s = camera.open();
  EXPECT_EQ(s.code(), ErrorCode::NotFound);
  EXPECT_EQ(s.message(), "no Kinect for Xbox 360 found (libfreenect sees 0 devices)");
  EXPECT_EQ(camera.start().code(), ErrorCode::InvalidState);
  Frame f;
  EXPECT_EQ(camera.read(f, 10), ReadStatus::DeviceLost);
  EXPECT_EQ(camera.lastError().message(), "camera is not streaming");
  camera.close();
  EXPECT_EQ(camera.open().code(), ErrorCode::NotFound);  // and again, no leak or crash
}

TEST(FreenectNoDevice, UnregistrableModeIsRefusedBeforeTouchingUsb) {
  CameraFreenectConfig config;
  config.width = 1280;
  config.height = 1024;
  config.fps = 15;
  Status s = CameraFreenect(config).open();
  EXPECT_EQ(s.code(), ErrorCode::Unsupported);
  EXPECT_EQ(s.message(),
            "mode 1280x1024@15 not supported by Kinect for Xbox 360 with registered "
            "depth; supported: 640x480@30");
}

}  // namespace
}  // namespace armcap::hal
