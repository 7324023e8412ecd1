// The capture thread of armcapd: camera life cycle, reconnection and per-frame sampling.
#include <armcap/daemon/capture_loop.h>

#include <armcap/daemon/event_loop.h>
#include <armcap/daemon/marker_pipeline.h>
#include <armcap/hal/recording.h>

#include <time.h>

#include <chrono>
#include <cstdio>

namespace armcap::daemon {

namespace {
double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

struct CaptureLoop::Recording {
  hal::RecordingWriter writer;
  bool failed = false;
};

CaptureLoop::CaptureLoop(CameraMaker makeCamera, SamplerMaker makeSampler, SampleWriter& writer,
                         CaptureSettings settings, CaptureCallbacks callbacks)
    : makeCamera_(std::move(makeCamera)),
      makeSampler_(std::move(makeSampler)),
      writer_(writer),
      settings_(settings),
      callbacks_(std::move(callbacks)) {}

CaptureLoop::~CaptureLoop() { stop(); }

void CaptureLoop::start() {
  if (thread_.joinable()) return;
  stopping_ = false;
  heartbeat_s_ = monotonicSeconds();
  thread_ = std::thread([this] { run(); });
}

void CaptureLoop::stop() {
  if (!thread_.joinable()) return;
  stopping_ = true;
  acknowledged_.notify_all();
  thread_.join();
}

void CaptureLoop::beginSession(int64_t sessionId, const std::string& recordingDir) {
  std::lock_guard<std::mutex> lock(mutex_);
  requestedSession_ = sessionId;
  requestedRecordingDir_ = recordingDir;
  ++requestGeneration_;
}

uint64_t CaptureLoop::endSession() {
  std::unique_lock<std::mutex> lock(mutex_);
  requestedSession_ = 0;
  requestedRecordingDir_.clear();
  const uint64_t generation = ++requestGeneration_;
  if (!thread_.joinable()) {
    appliedGeneration_ = generation;
    activeSession_ = 0;
  }
  // Bounded: the capture thread looks at requests at least every read timeout.
  acknowledged_.wait_for(lock, std::chrono::seconds(5),
                         [&] { return appliedGeneration_ >= generation || stopping_.load(); });
  return lastSessionFrames_;
}

bool CaptureLoop::healthy(double now_s) const { return now_s - heartbeat_s_.load() < 5.0; }

CaptureStats CaptureLoop::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

// Capture thread: takes the loop's session requests between two frames.
void CaptureLoop::applyRequests() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (appliedGeneration_ == requestGeneration_) return;
  if (activeSession_ != requestedSession_) {
    if (activeSession_ != 0) lastSessionFrames_ = activeSessionFrames_;
    sampler_.reset();  // a new session starts tracking afresh
    if (recording_) recording_->writer.close();
    recording_.reset();
    activeSession_ = requestedSession_;
    activeSessionFrames_ = 0;
    if (activeSession_ != 0 && !requestedRecordingDir_.empty()) {
      recording_ = std::make_unique<Recording>();
      recording_->failed = true;  // opened at the first frame, when the camera is known
    }
  }
  appliedGeneration_ = requestGeneration_;
  acknowledged_.notify_all();
}

void CaptureLoop::lose(const std::string& reason) {
  if (camera_) camera_->close();
  streaming_ = false;
  reportDown(reason);
  justLost_ = true;  // the reopen that fails right after says the same: not reported again
}

// Once per distinct reason: a camera that keeps failing the same way (a reopen that stalls
// again, a device still missing) is one log line and one fault, not one every reconnect.
void CaptureLoop::reportDown(const std::string& reason) {
  if (everReported_ && !upReported_ && reason == lastDownReason_) return;
  everReported_ = true;
  upReported_ = false;
  lastDownReason_ = reason;
  if (callbacks_.cameraDown) callbacks_.cameraDown(reason);
}

void CaptureLoop::run() {
  hal::Frame frame;
  double nextAttempt_s = 0;
  double lastUsable_s = 0;  // the last usable frame (or the open), for the stall timeout
  double lastAny_s = 0;     // the last frame of any kind: tells a stall from bad frames
  FrameFault lastBad = FrameFault::None;
  bool opened = false;  // an open succeeded before: the next one is a reconnect
  uint64_t lastNumber = 0;
  bool haveNumber = false;
  std::string recordingDir;

  while (!stopping_) {
    heartbeat_s_ = monotonicSeconds();
    applyRequests();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      recordingDir = requestedRecordingDir_;
    }

    if (!streaming_) {
      const double now = monotonicSeconds();
      if (now < nextAttempt_s) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      nextAttempt_s = now + settings_.reconnectInterval_s;
      hal::Status status;
      if (!camera_) {
        auto made = makeCamera_();
        if (made)
          camera_ = std::move(made.value());
        else
          status = made.status();
      }
      if (camera_) {
        status = camera_->open();
        if (status) status = camera_->start();
        if (!status) camera_->close();
      }
      if (status) {
        streaming_ = true;
        lastUsable_s = lastAny_s = monotonicSeconds();
        lastBad = FrameFault::None;
        haveNumber = false;
        if (opened) {
          std::lock_guard<std::mutex> lock(mutex_);
          ++stats_.reconnects;
        }
        opened = true;
        justLost_ = false;
        // cameraUp waits for the first usable frame (see CaptureCallbacks).
      } else if (justLost_) {
        justLost_ = false;
        lastDownReason_ = status.message();
      } else {
        reportDown(status.message());
      }
      continue;
    }

    const hal::ReadStatus got = camera_->read(frame, settings_.readTimeout_ms);
    const double now = monotonicSeconds();
    if (got != hal::ReadStatus::Frame && got != hal::ReadStatus::Timeout) {
      const std::string detail = camera_->lastError().message();
      lose(got == hal::ReadStatus::DeviceLost
               ? "camera lost" + (detail.empty() ? "" : ": " + detail)
           : got == hal::ReadStatus::EndOfStream ? std::string("camera: end of stream")
                                                 : "camera error: " + detail);
      nextAttempt_s = now + settings_.reconnectInterval_s;
      continue;
    }

    FrameCheck check;
    int64_t session = 0;
    if (got == hal::ReadStatus::Frame) {
      lastAny_s = now;
      check = checkFrame(frame, camera_->info().intrinsics);
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.framesRead;
      if (check.fault == FrameFault::WrongSize) ++stats_.framesWrongSize;
      if (check.fault == FrameFault::GarbageDepth) ++stats_.framesGarbageDepth;
      if (haveNumber && frame.number > lastNumber + 1)
        stats_.cameraNumberGaps += frame.number - lastNumber - 1;
      session = activeSession_;
      lastNumber = frame.number;
      haveNumber = true;
      if (check.usable()) {
        lastUsable_s = now;
        lastBad = FrameFault::None;
      } else {
        lastBad = check.fault;
      }
    }

    if (now - lastUsable_s > settings_.stallTimeout_s) {
      // The configured timeout, not the measured gap, so that a camera failing the same way
      // after each reconnect gives the same reason (reported once).
      char reason[128];
      if (now - lastAny_s > settings_.stallTimeout_s || lastBad == FrameFault::None)
        std::snprintf(reason, sizeof reason, "camera stalled: no frame for %.1f s",
                      settings_.stallTimeout_s);
      else
        std::snprintf(reason, sizeof reason, "camera frames unusable for %.1f s: %s",
                      settings_.stallTimeout_s, frameFaultName(lastBad));
      lose(reason);
      nextAttempt_s = now;  // a stall may clear at once: try again right away
      continue;
    }
    if (got != hal::ReadStatus::Frame) continue;
    if (check.usable() && !upReported_) {
      upReported_ = true;
      everReported_ = true;
      if (callbacks_.cameraUp) callbacks_.cameraUp(camera_->info());
    }
    // A frame of the wrong size is dropped: the tracker would read outside its buffers.
    // Noise for depth is sampled: the pipeline keeps the image positions, no 3D.
    if (session == 0 || check.fault == FrameFault::WrongSize) continue;
    sampleFrame(frame, session, recordingDir, now);
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (activeSession_ != 0) lastSessionFrames_ = activeSessionFrames_;
    activeSession_ = 0;
    appliedGeneration_ = requestGeneration_;
    if (recording_) recording_->writer.close();
    recording_.reset();
  }
  acknowledged_.notify_all();
  sampler_.reset();
  if (camera_) camera_->close();
  streaming_ = false;
}

// Capture thread: a session frame: track, lift, queue for SQLite (never waits for the
// database).
void CaptureLoop::sampleFrame(const hal::Frame& frame, int64_t session,
                              const std::string& recordingDir, double now) {
  const double cpuStart = threadCpuSeconds();
  if (!sampler_) {
    sampler_ = makeSampler_(camera_->info());
    if (callbacks_.sessionStarted) callbacks_.sessionStarted(session, sampler_->bodyFromCamera());
    if (recording_ && !recordingDir.empty()) {
      const hal::Status opened = recording_->writer.open(recordingDir, camera_->info());
      recording_->failed = !opened;
      if (!opened && callbacks_.recordingFailed)
        callbacks_.recordingFailed(session, opened.message());
    }
  }
  SampleRow row = sampler_->sample(frame, *camera_);
  const bool queued = writer_.push(session, row);
  if (recording_ && !recording_->failed) {
    const hal::Status written = recording_->writer.write(frame);
    if (!written) {
      recording_->failed = true;
      if (callbacks_.recordingFailed) callbacks_.recordingFailed(session, written.message());
    }
  }
  const double elapsed = monotonicSeconds() - now;
  const double cpu = threadCpuSeconds() - cpuStart;
  std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.sessionFrames;
  ++activeSessionFrames_;
  if (!queued) ++stats_.samplesRefused;
  stats_.processTotal_s += elapsed;
  stats_.cpuTotal_s += cpu;
  if (elapsed > stats_.processMax_s) stats_.processMax_s = elapsed;
}

}  // namespace armcap::daemon
