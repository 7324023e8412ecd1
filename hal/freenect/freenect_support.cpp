// Pure parts of the libfreenect backend: clock unwrapping, conversions, pairing, messages.
#include "freenect_support.h"

#include <cmath>

namespace armcap::hal::freenect {

double DeviceClock::toSeconds(uint32_t ticks) {
  if (!started_) {
    started_ = true;
    newest_ = ticks;
    return ticks / kKinectClock_Hz;
  }
  // The signed 32-bit difference to the newest timestamp is right across a wrap and for
  // a slightly older timestamp of the other stream.
  const int32_t delta = static_cast<int32_t>(ticks - static_cast<uint32_t>(newest_));
  const int64_t unwrapped = newest_ + delta;
  if (delta > 0) newest_ = unwrapped;
  return static_cast<double>(unwrapped) / kKinectClock_Hz;
}

void rgbToBgr(const uint8_t* rgb, int width, int height, std::vector<uint8_t>& bgr) {
  const size_t n = static_cast<size_t>(width) * height;
  bgr.resize(3 * n);
  for (size_t i = 0; i < n; ++i) {
    bgr[3 * i] = rgb[3 * i + 2];
    bgr[3 * i + 1] = rgb[3 * i + 1];
    bgr[3 * i + 2] = rgb[3 * i];
  }
}

void registeredDepth(const uint16_t* mm, int width, int height, uint16_t maxDepth_mm,
                     std::vector<uint16_t>& depth) {
  const size_t n = static_cast<size_t>(width) * height;
  depth.resize(n);
  for (size_t i = 0; i < n; ++i) depth[i] = mm[i] > maxDepth_mm ? 0 : mm[i];
}

FramePairer::FramePairer(double maxPairGap_s, size_t maxQueuedColor)
    : maxPairGap_s_(maxPairGap_s), maxQueuedColor_(maxQueuedColor) {}

void FramePairer::pushColor(Frame color) { colors_.push_back(std::move(color)); }

void FramePairer::pushDepth(double deviceTime_s, std::vector<uint16_t> depth) {
  depths_.push_back({deviceTime_s, std::move(depth)});
  while (depths_.size() > 4) depths_.pop_front();
}

bool FramePairer::pop(Frame& out) {
  if (colors_.empty()) return false;
  Frame& color = colors_.front();
  const Depth* nearest = nullptr;
  for (const Depth& d : depths_) {
    if (nearest == nullptr ||
        std::abs(d.time_s - color.deviceTime_s) < std::abs(nearest->time_s - color.deviceTime_s))
      nearest = &d;
  }
  const bool paired = nearest != nullptr &&
                      std::abs(nearest->time_s - color.deviceTime_s) <= maxPairGap_s_ &&
                      nearest->values.size() == static_cast<size_t>(color.width) * color.height;
  const bool depthIsPast =
      !depths_.empty() && depths_.back().time_s > color.deviceTime_s + maxPairGap_s_;
  if (!paired && !depthIsPast && colors_.size() <= maxQueuedColor_) return false;
  out = std::move(color);
  colors_.pop_front();
  if (paired)
    out.depth = nearest->values;
  else
    out.depth.clear();
  return true;
}

void FramePairer::clear() {
  colors_.clear();
  depths_.clear();
}

Status openFailure(int rc, int deviceCount, const std::string& logged, const std::string& who,
                   const std::string& udevRulePath) {
  if (deviceCount == 0)
    return {ErrorCode::NotFound, "no Kinect for Xbox 360 found (libfreenect sees 0 devices)"};
  const std::string detail = logged.empty() ? "" : " (libfreenect: " + logged + ")";
  if (rc == -3 || logged.find("LIBUSB_ERROR_ACCESS") != std::string::npos)
    return {ErrorCode::PermissionDenied,
            "permission denied on USB device 045e:02ae; install " + udevRulePath +
                " into /etc/udev/rules.d/, run 'udevadm control --reload' and replug the Kinect"};
  if (rc == -6 || logged.find("LIBUSB_ERROR_BUSY") != std::string::npos)
    return {ErrorCode::Busy,
            who + " is busy: another process holds it (is armcapd running?)" + detail};
  return {ErrorCode::IoError,
          "cannot open " + who + " (error " + std::to_string(rc) + ")" + detail};
}

}  // namespace armcap::hal::freenect
