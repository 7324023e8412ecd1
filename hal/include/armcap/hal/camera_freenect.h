// The libfreenect camera backend: the Kinect for Xbox 360 (the paper's sensor).
//
// No libfreenect type appears here; hal/freenect/camera_freenect.cpp is the only file that
// includes libfreenect.h.
#pragma once

#include <armcap/hal/camera.h>
#include <armcap/hal/camera_usb.h>

#include <memory>
#include <string>
#include <vector>

namespace armcap::hal {

/// Configuration of CameraFreenect. Every field has the default the appliance uses.
/// UsbCameraSettings: serial wins over deviceIndex; intrinsicsOverride defaults to the
/// Kinect's nominal 525 px focal length at 640x480.
struct CameraFreenectConfig : UsbCameraSettings {
  int deviceIndex = 0;  ///< which Kinect when several are plugged in (libfreenect's order)
  /// libfreenect registers depth to colour (FREENECT_DEPTH_REGISTERED) only at 640x480,
  /// 30 Hz; anything else is refused with that explanation.
  int width = 640;
  int height = 480;
  int fps = 30;
  double silenceLimit_s = 2.0;  ///< streaming without a frame this long is DeviceLost
};

/// A Kinect libfreenect sees, without opening it.
struct FreenectDeviceEntry {
  int index = 0;
  std::string serial;  ///< camera serial number
};

/// Lists the Kinects on USB (camera subdevices only).
Result<std::vector<FreenectDeviceEntry>> listFreenectDevices();

/// The libfreenect backend of the camera HAL (camera.h's state machine): colour RGB->BGR
/// and depth registered to colour in millimetres, device timestamps from the Kinect's
/// 60 MHz clock (unwrapped), pairing within maxPairGap_s. libfreenect has no unplug event:
/// a failing event loop or silenceLimit_s without frames is ReadStatus::DeviceLost.
///
/// Threads: one thread at a time, as Camera says; while streaming, the object owns an
/// event thread that runs libfreenect's callbacks and hands frames to read() under a mutex.
class CameraFreenect : public Camera {
 public:
  explicit CameraFreenect(CameraFreenectConfig config = {});
  ~CameraFreenect() override;
  CameraFreenect(const CameraFreenect&) = delete;
  CameraFreenect& operator=(const CameraFreenect&) = delete;

  Status open() override;
  const CameraInfo& info() const override;
  Status start() override;
  ReadStatus read(Frame& frame, int timeout_ms) override;
  void stop() override;
  void close() override;
  /// Why read() said DeviceLost (event loop failure, or silenceLimit_s without frames).
  Status lastError() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace armcap::hal
