// The camera HAL: the one interface the appliance sees for every RGB-D source.
#pragma once

#include <armcap/hal/frame.h>
#include <armcap/hal/result.h>

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

namespace armcap::hal {

/// Outcome of a blocking read().
enum class ReadStatus {
  Frame,        ///< a frame was written to the output
  Timeout,      ///< nothing within the timeout; try again
  EndOfStream,  ///< a finite source is exhausted (replay); no further frames
  DeviceLost,   ///< the device vanished; close() and open() again to reconnect
  Error,        ///< the source cannot go on (e.g. a recording's PNG does not decode);
                ///< lastError() says why in one line. Further read()s return Error again.
};

/// Events delivered alongside frames in callback mode.
enum class CameraEvent { EndOfStream, DeviceLost, Error };

/// An RGB-D camera backend.
///
/// Lifecycle (every backend implements exactly this state machine):
///
///     Closed --open()--> Open --start()--> Streaming
///       ^                 |  ^                 |
///       +----close()------+  +-----stop()------+
///
/// close() from Streaming stops first. A failing open() leaves the camera Closed; calls in
/// the wrong state return ErrorCode::InvalidState. Device loss is not an error: read()
/// reports ReadStatus::DeviceLost (callback mode: CameraEvent::DeviceLost) and the owner
/// decides when to close() and open() again.
///
/// Threads: a Camera is used from one thread at a time, except that in callback mode the
/// callbacks run on the camera's own delivery thread (see start(FrameCallback, ...)).
class Camera {
 public:
  using FrameCallback = std::function<void(const Frame&)>;
  using EventCallback = std::function<void(CameraEvent, const std::string& detail)>;

  virtual ~Camera();

  /// Finds and opens the device or file; info() is valid afterwards.
  virtual Status open() = 0;
  /// What was opened. Only valid while Open or Streaming.
  virtual const CameraInfo& info() const = 0;
  /// Starts streaming for blocking read()s.
  virtual Status start() = 0;
  /// Blocks up to timeout_ms for the next frame. On ReadStatus::Frame, frame is filled.
  virtual ReadStatus read(Frame& frame, int timeout_ms) = 0;
  /// Stops streaming (Streaming -> Open). Idempotent.
  virtual void stop() = 0;
  /// Releases the device (-> Closed). Idempotent.
  virtual void close() = 0;
  /// Why the last read() returned ReadStatus::Error (or DeviceLost, where the backend
  /// knows); Status::ok() otherwise. A backend that never fails that way need not override.
  virtual Status lastError() const;

  /// Callback mode: start() and deliver every frame to onFrame on a delivery thread owned
  /// by this object, until stopDelivery(), end of stream, device loss or an error (then
  /// onEvent once, on the delivery thread; for CameraEvent::Error the detail is
  /// lastError().message()).
  Status startDelivery(FrameCallback onFrame, EventCallback onEvent);
  /// Ends callback mode: joins the delivery thread and stop()s the camera.
  void stopDelivery();

 private:
  std::thread delivery_;
  std::atomic<bool> deliveryRunning_{false};
};

/// Host CLOCK_MONOTONIC in seconds, for Frame::hostMonotonic_s.
double monotonicNow_s();

}  // namespace armcap::hal
