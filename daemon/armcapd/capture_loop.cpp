// The capture thread of armcapd: camera life cycle, reconnection and per-frame sampling.
#include <armcap/daemon/capture_loop.h>

#include <armcap/daemon/event_loop.h>
#include <armcap/daemon/marker_pipeline.h>
#include <armcap/hal/recording.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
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

// A calibration capture: the calibrator is made at the first frame, when the camera is known.
struct CaptureLoop::Calibration {
  algo::Side side = algo::Side::Right;
  double duration_s = 0;
  double started_s = 0;
  std::unique_ptr<SheetCalibrator> calibrator;
  std::vector<algo::DepthGrid> grids;  // every third frame's depth, for the scene reference
  std::vector<hal::Frame> gravityFrames;  // spread over the capture, for its gravity
  double lastGravityFrame_s = 0;
  int frames = 0;
};

// A camera check: grids of consecutive frames (capture thread), then the rotation against
// the reference and their gravity (check thread).
struct CaptureLoop::CameraCheckCapture {
  std::shared_ptr<const SceneReference> reference;  // null: gravity only
  int frames = 0;
  std::vector<algo::DepthGrid> grids;
  std::vector<hal::Frame> frameCopies;  // for measureGravity
  hal::CameraInfo camera;               // of the frames
  bool duringSession = false;           // a session recorded while they were taken
  bool gravityWhileRecording = false;   // ... and the depth planes are measured anyway
  uint64_t id = 0;                      // the request's
};

namespace {
constexpr int kReferenceEveryNthFrame = 3;
constexpr size_t kReferenceMaxFrames = 40;
constexpr double kCalibrationStretch = 3.0;
}  // namespace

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
  {
    std::lock_guard<std::mutex> lock(checkMutex_);
    checkStopping_ = false;
  }
  checkThread_ = std::thread([this] { runChecks(); });
  thread_ = std::thread([this] { run(); });
}

void CaptureLoop::stop() {
  if (!thread_.joinable()) return;
  stopping_ = true;
  acknowledged_.notify_all();
  thread_.join();
  {
    std::lock_guard<std::mutex> lock(checkMutex_);
    checkStopping_ = true;
    checkToEvaluate_.reset();
  }
  checkWake_.notify_all();
  checkThread_.join();
}

void CaptureLoop::beginSession(int64_t sessionId, const std::string& recordingDir) {
  std::lock_guard<std::mutex> lock(mutex_);
  // The previous session's count was returned by its endSession(); a session ended before
  // the capture thread took it had no frame.
  lastSessionFrames_ = 0;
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

void CaptureLoop::beginCalibration(algo::Side side, double duration_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  calibrationRequested_ = true;
  calibrationSide_ = side;
  calibrationDuration_s_ = duration_s;
  ++requestGeneration_;
}

void CaptureLoop::cancelCalibration() {
  std::unique_lock<std::mutex> lock(mutex_);
  calibrationRequested_ = false;
  const uint64_t generation = ++requestGeneration_;
  if (!thread_.joinable()) {
    appliedGeneration_ = generation;
    calibration_.reset();
  }
  acknowledged_.wait_for(lock, std::chrono::seconds(5),
                         [&] { return appliedGeneration_ >= generation || stopping_.load(); });
}

uint64_t CaptureLoop::beginCameraCheck(std::shared_ptr<const SceneReference> reference,
                                       int frames, bool gravityWhileRecording) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++checkId_;
  checkRequested_ = true;
  checkReference_ = std::move(reference);
  checkFrames_ = frames;
  checkGravityWhileRecording_ = gravityWhileRecording;
  ++requestGeneration_;
  return checkId_;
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
  if (!calibrationRequested_ || activeSession_ != 0) {
    calibration_.reset();
    calibrationRequested_ = false;
  } else if (!calibration_) {
    calibration_ = std::make_unique<Calibration>();
    calibration_->side = calibrationSide_;
    calibration_->duration_s = calibrationDuration_s_;
  }
  if (checkRequested_) {
    check_ = std::make_unique<CameraCheckCapture>();
    check_->reference = std::move(checkReference_);
    check_->frames = std::max(1, checkFrames_);
    check_->gravityWhileRecording = checkGravityWhileRecording_;
    check_->id = checkId_;
    checkReference_.reset();
    checkRequested_ = false;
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

// The capture thread's loop. Each pass applies the event loop's requests (begin or end a
// session) and then does one step for the camera's state:
//
//   state      event                                      next       action
//   ---------  -----------------------------------------  ---------  -------------------------
//   closed     before the next attempt is due             closed     sleep 50 ms
//   closed     make, open() and start() succeed           streaming  a reconnect unless first
//   closed     any of them fails                          closed     cameraDown(reason), unless
//                                                                    right after a loss
//   streaming  read(): device lost, error, end of stream  closed     lose(reason); next attempt
//                                                                    after reconnect_interval_s
//   streaming  no usable frame for stall_timeout_s        closed     lose(stalled or unusable);
//                                                                    next attempt at once
//   streaming  a frame                                    streaming  counted; the first usable
//                                                                    one: cameraUp; in a session
//                                                                    sampled (not a wrong size)
//   streaming  read() times out                           streaming  the stall check only
//
// cameraUp and cameraDown follow CaptureCallbacks' table (reportDown says each reason once).
// On stop the session ends, the recording closes and so does the camera.
struct CaptureLoop::Stream {
  double nextAttempt_s = 0;
  double lastUsable_s = 0;  // the last usable frame (or the open), for the stall timeout
  double lastAny_s = 0;     // the last frame of any kind: tells a stall from bad frames
  FrameFault lastBad = FrameFault::None;
  bool opened = false;  // an open succeeded before: the next one is a reconnect
  uint64_t lastNumber = 0;
  bool haveNumber = false;
};

void CaptureLoop::run() {
  Stream stream;
  hal::Frame frame;
  std::string recordingDir;
  while (!stopping_) {
    heartbeat_s_ = monotonicSeconds();
    applyRequests();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      recordingDir = requestedRecordingDir_;
    }
    if (streaming_)
      readFrame(stream, frame, recordingDir);
    else
      tryOpen(stream);
  }
  endRun();
}

// State closed: opens and starts the camera once the next attempt is due.
void CaptureLoop::tryOpen(Stream& stream) {
  const double now = monotonicSeconds();
  if (now < stream.nextAttempt_s) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return;
  }
  stream.nextAttempt_s = now + settings_.reconnectInterval_s;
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
    stream.lastUsable_s = stream.lastAny_s = monotonicSeconds();
    stream.lastBad = FrameFault::None;
    stream.haveNumber = false;
    if (stream.opened) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.reconnects;
    }
    stream.opened = true;
    justLost_ = false;
    // cameraUp waits for the first usable frame (see CaptureCallbacks).
  } else if (justLost_) {
    justLost_ = false;
    lastDownReason_ = status.message();
  } else {
    reportDown(status.message());
  }
}

// State streaming: one read(), its frame counted, checked against the stall timeout and,
// in a session, sampled.
void CaptureLoop::readFrame(Stream& stream, hal::Frame& frame, const std::string& recordingDir) {
  const hal::ReadStatus got = camera_->read(frame, settings_.readTimeout_ms);
  const double now = monotonicSeconds();
  if (got != hal::ReadStatus::Frame && got != hal::ReadStatus::Timeout) {
    const std::string detail = camera_->lastError().message();
    lose(got == hal::ReadStatus::DeviceLost ? "camera lost" + (detail.empty() ? "" : ": " + detail)
         : got == hal::ReadStatus::EndOfStream ? std::string("camera: end of stream")
                                               : "camera error: " + detail);
    stream.nextAttempt_s = now + settings_.reconnectInterval_s;
    return;
  }

  FrameCheck check;
  int64_t session = 0;
  if (got == hal::ReadStatus::Frame) {
    stream.lastAny_s = now;
    check = checkFrame(frame, camera_->info().intrinsics);
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.framesRead;
    if (check.fault == FrameFault::WrongSize) ++stats_.framesWrongSize;
    if (check.fault == FrameFault::GarbageDepth) ++stats_.framesGarbageDepth;
    if (stream.haveNumber && frame.number > stream.lastNumber + 1)
      stats_.cameraNumberGaps += frame.number - stream.lastNumber - 1;
    session = activeSession_;
    stream.lastNumber = frame.number;
    stream.haveNumber = true;
    if (check.usable()) {
      stream.lastUsable_s = now;
      stream.lastBad = FrameFault::None;
    } else {
      stream.lastBad = check.fault;
    }
  }

  if (now - stream.lastUsable_s > settings_.stallTimeout_s) {
    // The configured timeout, not the measured gap, so that a camera failing the same way
    // after each reconnect gives the same reason (reported once).
    char reason[128];
    if (now - stream.lastAny_s > settings_.stallTimeout_s || stream.lastBad == FrameFault::None)
      std::snprintf(reason, sizeof reason, "camera stalled: no frame for %.1f s",
                    settings_.stallTimeout_s);
    else
      std::snprintf(reason, sizeof reason, "camera frames unusable for %.1f s: %s",
                    settings_.stallTimeout_s, frameFaultName(stream.lastBad));
    lose(reason);
    stream.nextAttempt_s = now;  // a stall may clear at once: try again right away
    return;
  }
  if (got != hal::ReadStatus::Frame) return;
  if (check.usable() && !upReported_) {
    upReported_ = true;
    everReported_ = true;
    if (callbacks_.cameraUp) callbacks_.cameraUp(camera_->info());
  }
  // A frame of the wrong size is dropped: the tracker would read outside its buffers.
  // Noise for depth is sampled: the pipeline keeps the image positions, no 3D.
  if (check.fault == FrameFault::WrongSize) return;
  if (session != 0) {
    sampleFrame(frame, session, recordingDir, now);
    if (check_) cameraCheckFrame(frame);  // the session's first frames, after sampling
  } else if (calibration_)
    calibrateFrame(frame, now);
  else if (check_)
    cameraCheckFrame(frame);
}

// Stop: the session ends (its frame count kept), the recording and the camera close.
void CaptureLoop::endRun() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (activeSession_ != 0) lastSessionFrames_ = activeSessionFrames_;
    activeSession_ = 0;
    appliedGeneration_ = requestGeneration_;
    if (recording_) recording_->writer.close();
    recording_.reset();
    calibration_.reset();
    calibrationRequested_ = false;
    check_.reset();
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
    if (callbacks_.sessionStarted) callbacks_.sessionStarted(session, sampler_->mounting());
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

// Capture thread: a frame of a calibration capture; once its time is up, the mounting goes
// to calibrationFinished and the capture ends.
void CaptureLoop::calibrateFrame(const hal::Frame& frame, double now) {
  Calibration& c = *calibration_;
  Mounting mounting;
  if (!c.calibrator) {
    c.started_s = now;
    try {
      c.calibrator = std::make_unique<SheetCalibrator>(camera_->info(), c.side);
    } catch (const std::invalid_argument& e) {  // a camera without usable intrinsics
      mounting.side = c.side;
      mounting.estimate.reason = e.what();
      c.duration_s = 0;
    }
  }
  if (c.calibrator) c.calibrator->addFrame(frame);
  if (c.frames++ % kReferenceEveryNthFrame == 0 && c.grids.size() < kReferenceMaxFrames) {
    algo::DepthGrid grid = frameDepthGrid(frame, camera_->info());
    if (!grid.empty()) c.grids.push_back(std::move(grid));
  }
  if (c.gravityFrames.size() < 2 * kGravityFrames &&
      (c.gravityFrames.empty() ||
       now - c.lastGravityFrame_s >= kGravitySpan_s / (kGravityFrames - 1))) {
    c.gravityFrames.push_back(frame);
    c.lastGravityFrame_s = now;
  }
  // A camera slower than it should be (a loaded box) has the capture run on, up to
  // kCalibrationStretch times its length, until enough frames showed the sheet to decide.
  const double elapsed = now - c.started_s;
  const bool enoughFrames =
      !c.calibrator || c.calibrator->framesPosed() >= algo::MountingParams{}.minFrames;
  if (elapsed < c.duration_s || (!enoughFrames && elapsed < kCalibrationStretch * c.duration_s))
    return;
  SceneReference reference;
  if (c.calibrator) {
    mounting = c.calibrator->result();
    if (!c.grids.empty()) {
      reference.depth = algo::medianGrid(c.grids, c.calibrator->sheetOutlines());
      reference.frames = static_cast<int>(c.grids.size());
    }
    GravityMeasurement gravity =
        timedGravity(c.gravityFrames, camera_->info(), "the calibration capture");
    if (gravity.estimate.found()) reference.gravity = std::move(gravity);
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    calibration_.reset();
    calibrationRequested_ = false;
  }
  if (callbacks_.calibrationFinished) callbacks_.calibrationFinished(mounting, reference);
}

// measureGravity on frames, its time counted in the stats (capture or check thread).
GravityMeasurement CaptureLoop::timedGravity(const std::vector<hal::Frame>& frames,
                                             const hal::CameraInfo& camera,
                                             const std::string& span, double* cost_s) {
  const double start = monotonicSeconds();
  GravityMeasurement gravity = measureGravity(frames, camera, span);
  const double elapsed = monotonicSeconds() - start;
  if (cost_s) *cost_s = elapsed;
  std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.gravityMeasurements;
  stats_.gravityTotal_s += elapsed;
  stats_.gravityMax_s = std::max(stats_.gravityMax_s, elapsed);
  return gravity;
}

// Capture thread: a frame of a camera check (against a depth reference, frames without
// depth do not count). The check's frames complete go to the check thread.
void CaptureLoop::cameraCheckFrame(const hal::Frame& frame) {
  CameraCheckCapture& c = *check_;
  if (c.reference && c.reference->frames > 0) {
    algo::DepthGrid grid = frameDepthGrid(frame, camera_->info());
    if (grid.empty()) return;
    c.grids.push_back(std::move(grid));
  }
  c.frameCopies.push_back(frame);
  if (activeSession_ != 0) c.duringSession = true;
  if (static_cast<int>(c.frameCopies.size()) < c.frames) return;
  c.camera = camera_->info();
  {
    std::lock_guard<std::mutex> lock(checkMutex_);
    checkToEvaluate_ = std::move(check_);
  }
  checkWake_.notify_one();
}

// Check thread: evaluates each check the capture thread hands over, then cameraChecked.
void CaptureLoop::runChecks() {
  std::unique_lock<std::mutex> lock(checkMutex_);
  for (;;) {
    checkWake_.wait(lock, [&] { return checkStopping_ || checkToEvaluate_ != nullptr; });
    if (checkStopping_) return;
    std::unique_ptr<CameraCheckCapture> check = std::move(checkToEvaluate_);
    lock.unlock();
    const CameraCheckResult result = evaluateCheck(*check);
    lock.lock();
    if (checkStopping_) return;
    if (callbacks_.cameraChecked) callbacks_.cameraChecked(result);
  }
}

// Check thread: the depth's rotation against the reference and the frames' gravity.
CameraCheckResult CaptureLoop::evaluateCheck(CameraCheckCapture& c) {
  CameraCheckResult result;
  result.id = c.id;
  algo::CameraRotation& rotation = result.rotation;
  if (c.grids.empty()) {
    rotation.reason = c.reference ? "no depth in the reference" : "no reference";
  } else {
    const algo::DepthGrid& reference = c.reference->depth;
    const algo::DepthGrid& first = c.grids.front();
    if (first.width != reference.width || first.height != reference.height ||
        first.step_px != reference.step_px) {
      rotation.reason = "the camera's image size differs from the reference's: calibrate again";
    } else {
      rotation = algo::estimateCameraRotation(reference, algo::medianGrid(c.grids));
    }
  }
  // An accelerometer's readings cost nothing. The depth planes cost a core for a tenth of a
  // second or more, which a recording session needs for its frames: not measured then,
  // unless asked.
  const bool accelerometer = std::any_of(c.frameCopies.begin(), c.frameCopies.end(),
                                         [](const hal::Frame& f) { return f.gravity_C.has_value(); });
  if (accelerometer || !c.duringSession || c.gravityWhileRecording) {
    result.gravity = timedGravity(c.frameCopies, c.camera,
                                  "the check's " + std::to_string(c.frameCopies.size()) + " frames",
                                  &result.gravityCost_s);
  } else {
    result.gravity.estimate.reason = "gravity from the depth planes is not measured while recording";
  }
  return result;
}

}  // namespace armcap::daemon
