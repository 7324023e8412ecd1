// The libfreenect backend's pure parts: the Kinect's 60 MHz clock across a wrap, RGB->BGR,
// registered depth, colour/depth pairing and the open-failure messages.
#include "freenect_support.h"

#include <gtest/gtest.h>

namespace armcap::hal::freenect {
namespace {

TEST(FreenectClock, SixtyMegahertzTicksBecomeSecondsAcrossTheWrap) {
  DeviceClock clock;
  const uint32_t start = 0xFFFFFFFFu - 1000000u;  // 16.7 ms before the 32-bit wrap
  const double t0 = clock.toSeconds(start);
  EXPECT_NEAR(t0, start / 60e6, 1e-12);
  // One frame (2,000,000 ticks = 33.3 ms) later the counter has wrapped.
  const double t1 = clock.toSeconds(start + 2000000u);
  EXPECT_NEAR(t1 - t0, 2000000 / 60e6, 1e-9);
  // The other stream's slightly older timestamp stays before it, not 71.6 s after.
  const double older = clock.toSeconds(start + 1900000u);
  EXPECT_NEAR(older - t0, 1900000 / 60e6, 1e-9);
  // A thousand frames on, still monotonic and exact.
  const double t2 = clock.toSeconds(start + 2000000u * 1000u);
  EXPECT_NEAR(t2 - t0, 1000 * 2000000 / 60e6, 1e-6);
  clock.reset();
  EXPECT_NEAR(clock.toSeconds(60000000u), 1.0, 1e-12);
}

TEST(FreenectConvert, RgbToBgrAndRegisteredDepth) {
  const uint8_t rgb[] = {10, 20, 30, 40, 50, 60};
  std::vector<uint8_t> bgr;
  rgbToBgr(rgb, 2, 1, bgr);
  EXPECT_EQ(bgr, (std::vector<uint8_t>{30, 20, 10, 60, 50, 40}));
  const uint16_t mm[] = {0, 800, 10000, 10001, 65535, 4095};
  std::vector<uint16_t> depth;
  registeredDepth(mm, 3, 2, 10000, depth);
  EXPECT_EQ(depth, (std::vector<uint16_t>{0, 800, 10000, 0, 0, 4095}));
}

Frame colorAt(double t_s) {
  Frame f;
  f.width = 2;
  f.height = 1;
  f.colorBgr.assign(6, 1);
  f.deviceTime_s = t_s;
  return f;
}

TEST(FreenectPairer, PairsWithinTheGapInEitherOrder) {
  FramePairer pairer(0.02);
  Frame out;
  pairer.pushColor(colorAt(1.000));
  EXPECT_FALSE(pairer.pop(out));  // its depth may still come
  pairer.pushDepth(1.002, {7, 8});
  ASSERT_TRUE(pairer.pop(out));
  EXPECT_DOUBLE_EQ(out.deviceTime_s, 1.000);
  EXPECT_EQ(out.depth, (std::vector<uint16_t>{7, 8}));
  // Depth first, then colour.
  pairer.pushDepth(1.0333, {9, 9});
  pairer.pushColor(colorAt(1.0334));
  ASSERT_TRUE(pairer.pop(out));
  EXPECT_EQ(out.depth, (std::vector<uint16_t>{9, 9}));
  EXPECT_FALSE(pairer.pop(out));
}

TEST(FreenectPairer, ColourWithoutDepthLeavesAloneWhenItsDepthCannotCome) {
  FramePairer pairer(0.02, 3);
  Frame out;
  pairer.pushColor(colorAt(2.000));
  pairer.pushDepth(2.050, {1, 1});  // already past 2.000 + 0.02
  ASSERT_TRUE(pairer.pop(out));
  EXPECT_FALSE(out.hasDepth());
  // A stalled depth stream: the fourth queued colour frame flushes the first.
  FramePairer stalled(0.02, 3);
  for (int i = 0; i < 3; ++i) stalled.pushColor(colorAt(3 + i / 30.0));
  EXPECT_FALSE(stalled.pop(out));
  stalled.pushColor(colorAt(3.1));
  ASSERT_TRUE(stalled.pop(out));
  EXPECT_DOUBLE_EQ(out.deviceTime_s, 3.0);
  EXPECT_FALSE(out.hasDepth());
  // Depth of the wrong size (a mode mix-up) is not attached.
  FramePairer sized(0.02);
  sized.pushColor(colorAt(4.0));
  sized.pushDepth(4.0, {1, 2, 3});
  sized.pushDepth(4.1, {1, 2});
  ASSERT_TRUE(sized.pop(out));
  EXPECT_FALSE(out.hasDepth());
}

TEST(FreenectErrors, OpenFailuresSayWhatToDo) {
  const std::string rule = "deploy/udev/60-armcap-camera.rules";
  Status none = openFailure(-1, 0, "", "Kinect for Xbox 360 #0", rule);
  EXPECT_EQ(none.code(), ErrorCode::NotFound);
  EXPECT_EQ(none.message(), "no Kinect for Xbox 360 found (libfreenect sees 0 devices)");
  Status denied = openFailure(-3, 1, "", "Kinect for Xbox 360 #0", rule);
  EXPECT_EQ(denied.code(), ErrorCode::PermissionDenied);
  EXPECT_EQ(denied.message(), "permission denied on USB device 045e:02ae; install " + rule +
                                  " into /etc/udev/rules.d/, run 'udevadm control --reload' and "
                                  "replug the Kinect");
  Status busy = openFailure(-6, 1, "Failed to claim camera interface: LIBUSB_ERROR_BUSY",
                            "Kinect for Xbox 360 #0", rule);
  EXPECT_EQ(busy.code(), ErrorCode::Busy);
  EXPECT_EQ(busy.message().rfind("Kinect for Xbox 360 #0 is busy", 0), 0u) << busy.message();
  Status other =
      openFailure(-1, 1, "Failed to open camera subdevice", "Kinect for Xbox 360 #0", rule);
  EXPECT_EQ(other.code(), ErrorCode::IoError);
  EXPECT_EQ(other.message(),
            "cannot open Kinect for Xbox 360 #0 (error -1) (libfreenect: Failed "
            "to open camera subdevice)");
}

}  // namespace
}  // namespace armcap::hal::freenect
