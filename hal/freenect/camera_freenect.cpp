// CameraFreenect: the camera HAL over libfreenect (Kinect for Xbox 360). The only .cpp of
// armcap that includes libfreenect.h. Everything testable without a Kinect lives in
// freenect_support.cpp; this file is the thin, hardware-only glue.
#include <armcap/hal/camera_freenect.h>

#include "freenect_support.h"

#include <libfreenect.h>

#include <sys/time.h>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

namespace armcap::hal {

namespace {

// libfreenect's log callback carries only the context: the last error of each context
// is kept here so that a failed open can quote it.
std::mutex gLogMutex;
std::map<freenect_context*, std::string> gLastLogged;

void logCallback(freenect_context* ctx, freenect_loglevel level, const char* msg) {
  if (level > FREENECT_LOG_WARNING || msg == nullptr) return;
  std::string line(msg);
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
  std::lock_guard<std::mutex> lock(gLogMutex);
  gLastLogged[ctx] = line;
}

std::string takeLogged(freenect_context* ctx) {
  std::lock_guard<std::mutex> lock(gLogMutex);
  std::string line = std::move(gLastLogged[ctx]);
  gLastLogged.erase(ctx);
  return line;
}

// A context quiet on stderr (messages go to logCallback), camera subdevice only: the motor
// and audio need not be accessible.
freenect_context* newContext() {
  freenect_context* ctx = nullptr;
  if (freenect_init(&ctx, nullptr) < 0) return nullptr;
  freenect_set_log_level(ctx, FREENECT_LOG_WARNING);
  freenect_set_log_callback(ctx, logCallback);
  freenect_select_subdevices(ctx, FREENECT_DEVICE_CAMERA);
  return ctx;
}

void deleteContext(freenect_context* ctx) {
  if (ctx == nullptr) return;
  freenect_shutdown(ctx);
  takeLogged(ctx);
}

const Status kNoLibusb{ErrorCode::IoError,
                       "libfreenect failed to initialise (libusb unavailable?)"};

}  // namespace

Result<std::vector<FreenectDeviceEntry>> listFreenectDevices() {
  freenect_context* ctx = newContext();
  if (ctx == nullptr) return kNoLibusb;
  std::vector<FreenectDeviceEntry> entries;
  freenect_device_attributes* list = nullptr;
  if (freenect_list_device_attributes(ctx, &list) >= 0) {
    int index = 0;
    for (freenect_device_attributes* a = list; a != nullptr; a = a->next, ++index)
      entries.push_back({index, a->camera_serial != nullptr ? a->camera_serial : ""});
    freenect_free_device_attributes(list);
  }
  deleteContext(ctx);
  return entries;
}

struct CameraFreenect::Impl {
  enum class State { Closed, Open, Streaming };

  CameraFreenectConfig config;
  State state = State::Closed;
  CameraInfo info;
  freenect_context* ctx = nullptr;
  freenect_device* dev = nullptr;

  // Shared with the event thread.
  std::mutex mutex;
  std::condition_variable arrived;
  freenect::FramePairer pairer;
  freenect::DeviceClock clock;
  double lastFrameHost_s = 0;
  std::atomic<bool> running{false};
  std::atomic<bool> lost{false};
  Status lostReason;  // why read() last said DeviceLost (lastError())
  std::thread events;
  uint64_t delivered = 0;

  explicit Impl(CameraFreenectConfig c) : config(std::move(c)), pairer(config.maxPairGap_s) {}

  static Impl* of(freenect_device* d) { return static_cast<Impl*>(freenect_get_user(d)); }

  static void onDepth(freenect_device* d, void* data, uint32_t ticks) {
    Impl* m = of(d);
    std::vector<uint16_t> depth;
    freenect::registeredDepth(static_cast<const uint16_t*>(data), m->config.width, m->config.height,
                              FREENECT_DEPTH_MM_MAX_VALUE, depth);
    std::lock_guard<std::mutex> lock(m->mutex);
    m->pairer.pushDepth(m->clock.toSeconds(ticks), std::move(depth));
    m->lastFrameHost_s = monotonicNow_s();
    m->arrived.notify_all();
  }

  static void onVideo(freenect_device* d, void* data, uint32_t ticks) {
    Impl* m = of(d);
    Frame color;
    color.width = m->config.width;
    color.height = m->config.height;
    color.depthFactor = 1000;
    color.hostMonotonic_s = monotonicNow_s();
    freenect::rgbToBgr(static_cast<const uint8_t*>(data), color.width, color.height,
                       color.colorBgr);
    std::lock_guard<std::mutex> lock(m->mutex);
    color.deviceTime_s = m->clock.toSeconds(ticks);
    m->pairer.pushColor(std::move(color));
    m->lastFrameHost_s = monotonicNow_s();
    m->arrived.notify_all();
  }

  // The event thread: libfreenect's callbacks run inside process_events. An error return
  // is what an unplugged Kinect looks like (libusb reports LIBUSB_ERROR_NO_DEVICE).
  void eventLoop() {
    while (running) {
      timeval timeout{0, 10000};
      if (freenect_process_events_timeout(ctx, &timeout) < 0) {
        lost = true;
        arrived.notify_all();
        return;
      }
    }
  }

  void stopStreaming() {
    running = false;
    if (events.joinable()) events.join();
    if (dev != nullptr) {
      freenect_stop_video(dev);
      freenect_stop_depth(dev);
    }
  }

  void closeAll() {
    stopStreaming();
    if (dev != nullptr) freenect_close_device(dev);
    dev = nullptr;
    deleteContext(ctx);
    ctx = nullptr;
    state = State::Closed;
  }
};

CameraFreenect::CameraFreenect(CameraFreenectConfig config)
    : impl_(std::make_unique<Impl>(std::move(config))) {}

CameraFreenect::~CameraFreenect() {
  stopDelivery();
  close();
}

Status CameraFreenect::open() {
  Impl& m = *impl_;
  if (m.state != Impl::State::Closed) return {ErrorCode::InvalidState, "camera is already open"};
  const CameraFreenectConfig& c = m.config;
  if (c.width != 640 || c.height != 480 || c.fps != 30)
    return {
        ErrorCode::Unsupported,
        "mode " + std::to_string(c.width) + "x" + std::to_string(c.height) + "@" +
            std::to_string(c.fps) +
            " not supported by Kinect for Xbox 360 with registered depth; supported: 640x480@30"};
  m.ctx = newContext();
  if (m.ctx == nullptr) return kNoLibusb;
  const int count = freenect_num_devices(m.ctx);
  const std::string who = c.serial.empty() ? "Kinect for Xbox 360 #" + std::to_string(c.deviceIndex)
                                           : "Kinect for Xbox 360 with serial " + c.serial;
  if (count > 0 && c.serial.empty() && c.deviceIndex >= count) {
    m.closeAll();
    return {ErrorCode::NotFound,
            who + " not found (libfreenect sees " + std::to_string(count) + " devices)"};
  }
  const int rc = count <= 0 ? -1
                 : c.serial.empty()
                     ? freenect_open_device(m.ctx, &m.dev, c.deviceIndex)
                     : freenect_open_device_by_camera_serial(m.ctx, &m.dev, c.serial.c_str());
  if (rc < 0 || m.dev == nullptr) {
    const Status s =
        freenect::openFailure(rc, count < 0 ? 0 : count, takeLogged(m.ctx), who, c.udevRulePath);
    m.dev = nullptr;
    m.closeAll();
    return s;
  }
  freenect_set_user(m.dev, &m);
  const freenect_frame_mode video =
      freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_VIDEO_RGB);
  const freenect_frame_mode depth =
      freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_REGISTERED);
  if (!video.is_valid || !depth.is_valid || freenect_set_video_mode(m.dev, video) < 0 ||
      freenect_set_depth_mode(m.dev, depth) < 0) {
    const std::string logged = takeLogged(m.ctx);
    m.closeAll();
    return {ErrorCode::Unsupported, who + " refused RGB 640x480 with registered depth" +
                                        (logged.empty() ? "" : " (libfreenect: " + logged + ")")};
  }
  freenect_set_depth_callback(m.dev, &Impl::onDepth);
  freenect_set_video_callback(m.dev, &Impl::onVideo);

  m.info = CameraInfo{};
  m.info.backend = "freenect";
  m.info.device = "Kinect for Xbox 360";
  m.info.serial = c.serial.empty() ? "#" + std::to_string(c.deviceIndex) : c.serial;
  m.info.intrinsics = c.intrinsicsOverride ? *c.intrinsicsOverride : Intrinsics{};
  m.info.depthFactor = 1000;  // FREENECT_DEPTH_REGISTERED is millimetres
  m.info.nominalRateHz = 30;
  m.lost = false;
  m.state = Impl::State::Open;
  return Status::ok();
}

const CameraInfo& CameraFreenect::info() const { return impl_->info; }
Status CameraFreenect::lastError() const { return impl_->lostReason; }

Status CameraFreenect::start() {
  Impl& m = *impl_;
  if (m.state == Impl::State::Streaming) return Status::ok();
  if (m.state != Impl::State::Open) return {ErrorCode::InvalidState, "camera is not open"};
  if (freenect_start_depth(m.dev) < 0 || freenect_start_video(m.dev) < 0) {
    freenect_stop_depth(m.dev);
    return {ErrorCode::IoError,
            "cannot start the streams of " + m.info.device + ": " + takeLogged(m.ctx)};
  }
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.pairer.clear();
    m.clock.reset();
    m.lastFrameHost_s = monotonicNow_s();
  }
  m.delivered = 0;
  m.lostReason = Status::ok();
  m.running = true;
  m.events = std::thread([&m] { m.eventLoop(); });
  m.state = Impl::State::Streaming;
  return Status::ok();
}

ReadStatus CameraFreenect::read(Frame& frame, int timeout_ms) {
  Impl& m = *impl_;
  if (m.state != Impl::State::Streaming) {
    m.lostReason = {ErrorCode::DeviceLost, "camera is not streaming"};
    return ReadStatus::DeviceLost;
  }
  std::unique_lock<std::mutex> lock(m.mutex);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    if (m.pairer.pop(frame)) {
      frame.number = m.delivered++;
      return ReadStatus::Frame;
    }
    if (m.lost || monotonicNow_s() - m.lastFrameHost_s > m.config.silenceLimit_s) {
      if (m.lostReason.isOk())
        m.lostReason = {ErrorCode::DeviceLost,
                        m.lost ? "libfreenect's event loop failed (Kinect unplugged?)"
                               : "no frame from the Kinect for " +
                                     std::to_string(m.config.silenceLimit_s) + " s"};
      m.lost = true;
      return ReadStatus::DeviceLost;
    }
    if (m.arrived.wait_until(lock, deadline) == std::cv_status::timeout) {
      if (m.pairer.pop(frame)) {
        frame.number = m.delivered++;
        return ReadStatus::Frame;
      }
      return ReadStatus::Timeout;
    }
  }
}

void CameraFreenect::stop() {
  Impl& m = *impl_;
  if (m.state != Impl::State::Streaming) return;
  m.stopStreaming();
  m.state = Impl::State::Open;
}

void CameraFreenect::close() {
  Impl& m = *impl_;
  if (m.state == Impl::State::Closed) return;
  m.closeAll();
}

}  // namespace armcap::hal
