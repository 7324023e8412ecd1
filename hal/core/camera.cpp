// Camera's callback mode, built once on top of every backend's blocking read().
#include <armcap/hal/camera.h>

#include <time.h>

namespace armcap::hal {

Camera::~Camera() {
  // A derived class must stopDelivery() in its own destructor (its read() is gone by now);
  // this is the last line of defence against std::terminate on a joinable thread.
  if (delivery_.joinable()) {
    deliveryRunning_ = false;
    delivery_.join();
  }
}

Status Camera::lastError() const { return Status::ok(); }

Status Camera::startDelivery(FrameCallback onFrame, EventCallback onEvent) {
  if (delivery_.joinable()) return {ErrorCode::InvalidState, "camera is already delivering frames"};
  if (Status s = start(); !s) return s;
  deliveryRunning_ = true;
  delivery_ = std::thread([this, onFrame = std::move(onFrame), onEvent = std::move(onEvent)] {
    Frame frame;
    while (deliveryRunning_) {
      // A short timeout keeps stopDelivery() responsive.
      switch (read(frame, 100)) {
        case ReadStatus::Frame:
          onFrame(frame);
          break;
        case ReadStatus::Timeout:
          break;
        case ReadStatus::EndOfStream:
          if (onEvent) onEvent(CameraEvent::EndOfStream, "end of recording");
          deliveryRunning_ = false;
          break;
        case ReadStatus::DeviceLost: {
          const Status why = lastError();
          if (onEvent)
            onEvent(CameraEvent::DeviceLost, why ? "camera disconnected" : why.message());
          deliveryRunning_ = false;
          break;
        }
        case ReadStatus::Error:
          if (onEvent) onEvent(CameraEvent::Error, lastError().message());
          deliveryRunning_ = false;
          break;
      }
    }
  });
  return Status::ok();
}

void Camera::stopDelivery() {
  deliveryRunning_ = false;
  if (delivery_.joinable()) delivery_.join();
  stop();
}

double monotonicNow_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace armcap::hal
