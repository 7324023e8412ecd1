// The OpenNI2 backend's pure helpers: conversions, mode checks, the USB node lookup behind
// the permission-denied message, intrinsics from the field of view.
#include "openni2_support.h"

#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace armcap::hal {
namespace {

TEST(OpenNI2Support, RgbToBgrSwapsChannelsAndHonoursStride) {
  // 2x2 image, rows 8 bytes apart (2 bytes of padding).
  const uint8_t rgb[] = {1, 2, 3, 4, 5, 6, 0, 0, 7, 8, 9, 10, 11, 12, 0, 0};
  std::vector<uint8_t> bgr;
  rgbToBgr(rgb, 8, 2, 2, bgr);
  EXPECT_EQ(bgr, (std::vector<uint8_t>{3, 2, 1, 6, 5, 4, 9, 8, 7, 12, 11, 10}));
}

TEST(OpenNI2Support, CopyDepthDropsRowPadding) {
  const uint16_t rows[] = {1000, 2000, 0xffff, 0, 3000, 0xffff};  // stride 6 bytes, width 2
  std::vector<uint16_t> depth;
  copyDepth(reinterpret_cast<const uint8_t*>(rows), 6, 2, 2, depth);
  EXPECT_EQ(depth, (std::vector<uint16_t>{1000, 2000, 0, 3000}));
}

TEST(OpenNI2Support, IntrinsicsFromFieldOfView) {
  // A Kinect's 57 x 43 degrees at 640x480: fx = 640 / (2 tan(28.5 deg)) = 589.37 px.
  const double deg = M_PI / 180;
  Intrinsics k = intrinsicsFromFieldOfView(640, 480, 57 * deg, 43 * deg);
  EXPECT_NEAR(k.fx, 589.37, 0.01);
  EXPECT_NEAR(k.fy, 609.28, 0.01);
  EXPECT_DOUBLE_EQ(k.cx, 319.5);
  EXPECT_DOUBLE_EQ(k.cy, 239.5);
  EXPECT_EQ(k.width, 640);
  Intrinsics d = scaledDefaultIntrinsics(320, 240);
  EXPECT_DOUBLE_EQ(d.fx, 262.5);
  EXPECT_DOUBLE_EQ(d.cx, 159.5);
}

TEST(OpenNI2Support, ModeCheckListsTheOfferedModes) {
  const std::vector<OpenNI2Mode> offered = {{640, 480, 30}, {1280, 1024, 15}};
  EXPECT_TRUE(checkModeOffered({640, 480, 30}, offered, "RGB888", "PrimeSense Carmine"));
  Status s = checkModeOffered({1280, 1024, 30}, offered, "RGB888", "PrimeSense Carmine");
  EXPECT_EQ(s.code(), ErrorCode::Unsupported);
  EXPECT_EQ(s.message(),
            "mode 1280x1024@30 RGB888 not supported by PrimeSense Carmine; "
            "supported: 640x480@30 RGB888, 1280x1024@15 RGB888");
  EXPECT_EQ(checkModeOffered({640, 480, 30}, {}, "RGB888", "X").message(),
            "mode 640x480@30 RGB888 not supported by X; supported: none");
}

TEST(OpenNI2Support, OniPathsAreRecognised) {
  EXPECT_TRUE(isOniFilePath("session.oni"));
  EXPECT_TRUE(isOniFilePath("/data/Session.ONI"));
  EXPECT_TRUE(isOniFilePath("file:///data/x"));
  EXPECT_FALSE(isOniFilePath("/data/session"));
  EXPECT_FALSE(isOniFilePath("oni"));
  EXPECT_FALSE(isOniFilePath("1d27/0601@2/5"));
  EXPECT_EQ(stripFileScheme("file:///a/b.oni"), "/a/b.oni");
  EXPECT_EQ(stripFileScheme("/a/b.oni"), "/a/b.oni");
}

// A fake sysfs tree: the lookup finds bus 2, device 5 of 1d27:0601 and ignores others.
TEST(OpenNI2Support, UsbNodeLookupReadsSysfs) {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::path(::testing::TempDir()) / ("armcap-sysfs-" + std::to_string(::getpid()));
  fs::remove_all(root);
  auto device = [&](const char* name, const char* vendor, const char* product, int bus, int dev) {
    fs::create_directories(root / name);
    std::ofstream(root / name / "idVendor") << vendor << "\n";
    std::ofstream(root / name / "idProduct") << product << "\n";
    std::ofstream(root / name / "busnum") << bus << "\n";
    std::ofstream(root / name / "devnum") << dev << "\n";
  };
  device("1-1", "045e", "02ae", 1, 3);
  device("2-4", "1d27", "0601", 2, 5);
  fs::create_directories(root / "usb1");  // a hub entry without ids
  EXPECT_EQ(usbNodePath(0x1d27, 0x0601, root.string(), "/dev/bus/usb"), "/dev/bus/usb/002/005");
  EXPECT_EQ(usbNodePath(0x045e, 0x02ae, root.string(), "/dev/bus/usb"), "/dev/bus/usb/001/003");
  EXPECT_EQ(usbNodePath(0x1d27, 0x0609, root.string(), "/dev/bus/usb"), "");
  EXPECT_EQ(usbNodePath(0x1d27, 0x0601, "/nonexistent", "/dev/bus/usb"), "");
  fs::remove_all(root);
}

TEST(OpenNI2Support, OpenFailuresBecomeActionableStatuses) {
  const OpenNI2DeviceEntry carmine{"1d27/0601@2/5", "PrimeSense", "Carmine 1.09", 0x1d27, 0x0601};
  CameraOpenNI2Config config;
  config.usbSysfsRoot = "/nonexistent";
  Status denied = openFailure(carmine, "usb open failed: LIBUSB_ERROR_ACCESS", config);
  EXPECT_EQ(denied.code(), ErrorCode::PermissionDenied);
  EXPECT_EQ(denied.message(),
            "permission denied on USB device 1d27:0601; install deploy/udev/60-armcap-camera.rules "
            "into /etc/udev/rules.d/, run 'udevadm control --reload' and replug the camera");
  Status busy = openFailure(carmine, "claim interface: LIBUSB_ERROR_BUSY", config);
  EXPECT_EQ(busy.code(), ErrorCode::Busy);
  EXPECT_EQ(busy.message(),
            "depth camera PrimeSense Carmine 1.09 (1d27/0601@2/5) is busy: another "
            "process holds it (is armcapd running?)");
  Status other = openFailure(carmine, "firmware timeout", config);
  EXPECT_EQ(other.code(), ErrorCode::IoError);
  EXPECT_EQ(other.message(),
            "cannot open depth camera PrimeSense Carmine 1.09 (1d27/0601@2/5): firmware timeout");
}

}  // namespace
}  // namespace armcap::hal
