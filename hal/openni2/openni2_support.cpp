// Pure helpers of the OpenNI2 backend: conversions, mode checks, actionable error messages.
#include "openni2_support.h"

#include <dirent.h>
#include <unistd.h>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace armcap::hal {

namespace {

bool contains(const std::string& haystack, const char* needle) {
  return haystack.find(needle) != std::string::npos;
}

// Reads the first token of a sysfs attribute file; "" when absent.
std::string readToken(const std::string& path) {
  std::ifstream in(path);
  std::string token;
  in >> token;
  return token;
}

std::string usbId(int vendorId, int productId) {
  char id[16];
  std::snprintf(id, sizeof(id), "%04x:%04x", vendorId & 0xffff, productId & 0xffff);
  return id;
}

}  // namespace

bool isOniFilePath(const std::string& path) {
  if (path.rfind("file://", 0) == 0) return true;
  if (path.size() < 4) return false;
  std::string ext = path.substr(path.size() - 4);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".oni";
}

std::string stripFileScheme(const std::string& uri) {
  return uri.rfind("file://", 0) == 0 ? uri.substr(7) : uri;
}

Intrinsics intrinsicsFromFieldOfView(int width, int height, double hfov_rad, double vfov_rad) {
  Intrinsics k;
  k.width = width;
  k.height = height;
  k.fx = width / (2.0 * std::tan(hfov_rad / 2.0));
  k.fy = height / (2.0 * std::tan(vfov_rad / 2.0));
  k.cx = (width - 1) / 2.0;
  k.cy = (height - 1) / 2.0;
  return k;
}

Intrinsics scaledDefaultIntrinsics(int width, int height) {
  Intrinsics k;
  const double scale = width / 640.0;
  k.width = width;
  k.height = height;
  k.fx = 525.0 * scale;
  k.fy = 525.0 * scale;
  k.cx = (width - 1) / 2.0;
  k.cy = (height - 1) / 2.0;
  return k;
}

std::string describeMode(const OpenNI2Mode& mode) {
  return std::to_string(mode.width) + "x" + std::to_string(mode.height) + "@" +
         std::to_string(mode.fps);
}

Status checkModeOffered(const OpenNI2Mode& mode, const std::vector<OpenNI2Mode>& offered,
                        const std::string& formatName, const std::string& deviceName) {
  std::string list;
  for (const OpenNI2Mode& m : offered) {
    if (m.width == mode.width && m.height == mode.height && m.fps == mode.fps) return Status::ok();
    list += (list.empty() ? "" : ", ") + describeMode(m) + " " + formatName;
  }
  return {ErrorCode::Unsupported, "mode " + describeMode(mode) + " " + formatName +
                                      " not supported by " + deviceName +
                                      "; supported: " + (list.empty() ? "none" : list)};
}

std::string describeDevices(const std::vector<OpenNI2DeviceEntry>& devices) {
  if (devices.empty()) return "none";
  std::string text;
  for (const OpenNI2DeviceEntry& d : devices)
    text += (text.empty() ? "" : ", ") + d.vendor + " " + d.name + " at " + d.uri;
  return text;
}

std::string usbNodePath(int vendorId, int productId, const std::string& sysfsRoot,
                        const std::string& devRoot) {
  DIR* dir = ::opendir(sysfsRoot.c_str());
  if (dir == nullptr) return "";
  std::string node;
  while (dirent* entry = ::readdir(dir)) {
    if (entry->d_name[0] == '.') continue;
    const std::string base = sysfsRoot + "/" + entry->d_name + "/";
    const std::string vendor = readToken(base + "idVendor");
    const std::string product = readToken(base + "idProduct");
    if (vendor.empty() || product.empty()) continue;
    if (std::strtol(vendor.c_str(), nullptr, 16) != vendorId ||
        std::strtol(product.c_str(), nullptr, 16) != productId)
      continue;
    const std::string bus = readToken(base + "busnum"), dev = readToken(base + "devnum");
    if (bus.empty() || dev.empty()) continue;
    char path[64];
    std::snprintf(path, sizeof(path), "/%03ld/%03ld", std::strtol(bus.c_str(), nullptr, 10),
                  std::strtol(dev.c_str(), nullptr, 10));
    node = devRoot + path;
    break;
  }
  ::closedir(dir);
  return node;
}

Status openFailure(const OpenNI2DeviceEntry& device, const std::string& extendedError,
                   const CameraOpenNI2Config& config) {
  const std::string id = usbId(device.usbVendorId, device.usbProductId);
  const std::string name = device.vendor + " " + device.name + " (" + device.uri + ")";
  const std::string node =
      usbNodePath(device.usbVendorId, device.usbProductId, config.usbSysfsRoot, config.usbDevRoot);
  const bool nodeDenied = !node.empty() && ::access(node.c_str(), R_OK | W_OK) != 0;
  if (nodeDenied || contains(extendedError, "LIBUSB_ERROR_ACCESS") ||
      contains(extendedError, "ermission denied"))
    return {ErrorCode::PermissionDenied,
            "permission denied on USB device " + id + (node.empty() ? "" : " (" + node + ")") +
                "; install " + config.udevRulePath +
                " into /etc/udev/rules.d/, run 'udevadm control --reload' and replug the camera"};
  if (contains(extendedError, "LIBUSB_ERROR_BUSY") || contains(extendedError, "busy") ||
      contains(extendedError, "in use"))
    return {ErrorCode::Busy,
            "depth camera " + name + " is busy: another process holds it (is armcapd running?)"};
  return {ErrorCode::IoError, "cannot open depth camera " + name + ": " + extendedError};
}

void rgbToBgr(const uint8_t* rgb, int strideBytes, int width, int height,
              std::vector<uint8_t>& bgr) {
  bgr.resize(static_cast<size_t>(width) * height * 3);
  uint8_t* out = bgr.data();
  for (int y = 0; y < height; ++y) {
    const uint8_t* row = rgb + static_cast<size_t>(y) * strideBytes;
    for (int x = 0; x < width; ++x, out += 3, row += 3) {
      out[0] = row[2];
      out[1] = row[1];
      out[2] = row[0];
    }
  }
}

void copyDepth(const uint8_t* rows, int strideBytes, int width, int height,
               std::vector<uint16_t>& depth) {
  depth.resize(static_cast<size_t>(width) * height);
  for (int y = 0; y < height; ++y)
    std::memcpy(depth.data() + static_cast<size_t>(y) * width,
                rows + static_cast<size_t>(y) * strideBytes, static_cast<size_t>(width) * 2);
}

}  // namespace armcap::hal
