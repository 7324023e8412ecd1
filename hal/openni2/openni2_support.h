// Pure helpers of the OpenNI2 backend (no OpenNI2 types): pixel conversion, mode checks and
// the error messages a person can act on. Unit-tested in tests/openni2/openni2_support_test.cpp.
#pragma once

#include <armcap/hal/camera_openni2.h>

#include <cstdint>
#include <string>
#include <vector>

namespace armcap::hal {

/// "640x480@30".
std::string describeMode(const OpenNI2Mode& mode);

/// Ok when mode is among offered; otherwise Unsupported with "mode 1280x1024@30 RGB888 not
/// supported by PrimeSense Carmine 1.09; supported: 640x480@30 RGB888, ...".
Status checkModeOffered(const OpenNI2Mode& mode, const std::vector<OpenNI2Mode>& offered,
                        const std::string& formatName, const std::string& deviceName);

/// "PrimeSense Carmine 1.09 at 1d27/0601@2/5, ..." for messages; "none" when empty.
std::string describeDevices(const std::vector<OpenNI2DeviceEntry>& devices);

/// The /dev/bus/usb/BBB/DDD node of the first USB device vendorId:productId found under
/// sysfsRoot (its idVendor, idProduct, busnum, devnum files), or "" when there is none.
std::string usbNodePath(int vendorId, int productId, const std::string& sysfsRoot,
                        const std::string& devRoot);

/// Turns a failed OpenNI2 device open into one actionable Status: PermissionDenied (the USB
/// node is not accessible, or libusb said LIBUSB_ERROR_ACCESS) naming the udev rule, Busy
/// (LIBUSB_ERROR_BUSY / "in use"), else IoError with OpenNI2's own words.
Status openFailure(const OpenNI2DeviceEntry& device, const std::string& extendedError,
                   const CameraOpenNI2Config& config);

/// "file://PATH" -> "PATH"; anything else unchanged.
std::string stripFileScheme(const std::string& uri);

/// A Kinect's nominal intrinsics (525 px focal length at 640x480) scaled to width x height.
Intrinsics scaledDefaultIntrinsics(int width, int height);

/// Packed BGR (width*height*3) from RGB888 rows strideBytes apart.
void rgbToBgr(const uint8_t* rgb, int strideBytes, int width, int height,
              std::vector<uint8_t>& bgr);

/// Packed depth (width*height) from 16-bit rows strideBytes apart.
void copyDepth(const uint8_t* rows, int strideBytes, int width, int height,
               std::vector<uint16_t>& depth);

}  // namespace armcap::hal
