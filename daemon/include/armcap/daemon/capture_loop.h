// The capture thread: owns the camera, reconnects it, and turns session frames into samples.
#pragma once

#include <armcap/daemon/camera_check.h>
#include <armcap/daemon/mounting.h>
#include <armcap/daemon/sample_writer.h>
#include <armcap/daemon/storage.h>
#include <armcap/hal/camera.h>
#include <armcap/hal/result.h>

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

namespace armcap::daemon {

/// Per-frame work of one session: the marker tracker (and, on the simulator, the ground
/// truth). A new one is made for every session, so tracking state never crosses sessions.
/// Runs on the capture thread.
class FrameSampler {
 public:
  virtual ~FrameSampler() = default;
  /// One frame -> one stored sample. camera is the one that produced the frame.
  virtual SampleRow sample(const hal::Frame& frame, const hal::Camera& camera) = 0;
  /// The rotation p_B = R_BC p_C the tracker uses (chooseMounting).
  virtual std::array<double, 9> bodyFromCamera() const = 0;
  /// What bodyFromCamera() is and where it came from: a sampler that does not say is on an
  /// assumed mounting (kind Default).
  virtual MountingChoice mounting() const {
    MountingChoice c;
    c.bodyFromCamera = bodyFromCamera();
    return c;
  }
};

using CameraMaker = std::function<hal::Result<std::unique_ptr<hal::Camera>>()>;
using SamplerMaker = std::function<std::unique_ptr<FrameSampler>(const hal::CameraInfo&)>;

struct CaptureSettings {
  double reconnectInterval_s = 3.0;  ///< [camera] reconnect_interval_s
  /// [camera] stall_timeout_s: this long without a usable frame (none at all, or only
  /// frames of the wrong size or with noise for depth) is a camera loss.
  double stallTimeout_s = 2.0;
  int readTimeout_ms = 100;  ///< one read(): bounds how late a request is seen
};

/// A camera check (CaptureLoop::beginCameraCheck) over its frames.
struct CameraCheckResult {
  uint64_t id = 0;  ///< beginCameraCheck's: an answer to an older request is told apart
  /// Against the reference's depth; measured false (with the reason) without one.
  algo::CameraRotation rotation;
  GravityMeasurement gravity;  ///< of the same frames (measureGravity)
  double gravityCost_s = 0;    ///< host time measureGravity took
};

/// Called on the capture thread (cameraChecked on the check thread); the daemon posts them
/// to its event loop.
///
/// The camera's states as the callbacks tell them:
///
///   state     event                                             callback
///   starting  open() fails                                      cameraDown(reason)
///   starting  opens; first usable frame                         cameraUp
///   up        lost, error, or stall_timeout_s without a usable  cameraDown(reason)
///             frame (stalled, or only bad frames)
///   down      reopens; first usable frame                       cameraUp
///   down      fails again (reopen fails, or opens and stalls)   cameraDown(reason) only if
///                                                               the reason is new
///
/// So up means "frames are arriving", not "open() worked": a camera that opens and then
/// sends nothing stays down however often it is reopened, and says so once.
struct CaptureCallbacks {
  std::function<void(const hal::CameraInfo&)> cameraUp;
  std::function<void(const std::string& reason)> cameraDown;
  /// The first frame of a session reached the sampler (with its body-from-camera rotation
  /// and where that came from).
  std::function<void(int64_t sessionId, const MountingChoice& mounting)> sessionStarted;
  /// Writing the session's images failed ([session] keep_recording); capture goes on.
  std::function<void(int64_t sessionId, const std::string& error)> recordingFailed;
  /// A calibration capture (beginCalibration) ended: the mounting from its frames, whatever
  /// its verdict (measuredAt and capture left for the caller), and the still scene's
  /// reference from the same frames (frames 0 when no frame had depth).
  std::function<void(const Mounting& mounting, const SceneReference& reference)> calibrationFinished;
  /// A camera check (beginCameraCheck) ended: the rotation against its reference and the
  /// gravity of its frames.
  std::function<void(const CameraCheckResult& result)> cameraChecked;
};

/// Counters for status, logs and bench_daemon.
struct CaptureStats {
  uint64_t framesRead = 0;        ///< every frame the camera delivered
  uint64_t sessionFrames = 0;     ///< frames turned into samples
  uint64_t cameraNumberGaps = 0;  ///< frames the camera numbered but never delivered
  uint64_t samplesRefused = 0;    ///< the writer queue was full: samples lost
  /// Frames dropped unsampled: their size differs from the camera's intrinsics (or their
  /// buffers from their size), so the tracker would read the wrong pixels.
  uint64_t framesWrongSize = 0;
  /// Frames whose depth is noise (checkFrame): sampled without 3D positions.
  uint64_t framesGarbageDepth = 0;
  double processTotal_s = 0;  ///< host time in the sampler (tracker), all frames
  double processMax_s = 0;
  double cpuTotal_s = 0;  ///< capture thread CPU time while sampling
  uint64_t reconnects = 0;
  uint64_t gravityMeasurements = 0;  ///< measureGravity runs (camera checks, calibrations)
  double gravityTotal_s = 0;         ///< host time in them (capture and check threads)
  double gravityMax_s = 0;
};

/// Threads: start/stop/beginSession/endSession/stats/healthy from the event loop; the rest
/// runs on the two threads it owns. The capture thread reads the camera and samples every
/// frame; the check thread does what a camera check's frames cost (the depth's rotation
/// against the reference, gravity from the depth planes: a tenth of a second to seconds),
/// so that neither a session's frames nor the event loop wait for it.
class CaptureLoop {
 public:
  CaptureLoop(CameraMaker makeCamera, SamplerMaker makeSampler, SampleWriter& writer,
              CaptureSettings settings, CaptureCallbacks callbacks);
  ~CaptureLoop();  ///< stop()s
  CaptureLoop(const CaptureLoop&) = delete;
  CaptureLoop& operator=(const CaptureLoop&) = delete;

  void start();
  /// Ends any session, closes the camera and joins both threads (a check still being
  /// evaluated is dropped: no cameraChecked after stop() returns).
  void stop();

  /// From the next frame on, samples go to sessionId. recordingDir non-empty also writes
  /// the RGB-D images there as a recording (hal/recording.md).
  void beginSession(int64_t sessionId, const std::string& recordingDir = "");
  /// No sample of the session is pushed after this returns (waits for the capture thread,
  /// at most about one read timeout plus one frame). Returns the session's frame count.
  uint64_t endSession();

  /// From the next frame on and for duration_s of frames, no session: the frames go to a
  /// SheetCalibrator for side, then calibrationFinished. Ignored while a session records.
  void beginCalibration(algo::Side side, double duration_s);
  /// Abandons a calibration capture (no calibrationFinished); waits like endSession().
  void cancelCalibration();

  /// From the next frame on, while no calibration captures (in a session, after each frame
  /// is sampled): frames consecutive frames (with depth, when the reference has depth) are
  /// compared with reference's depth, and their gravity measured (measureGravity), then
  /// cameraChecked. A null reference measures gravity only. A new request replaces one
  /// under way. Gravity from the depth planes costs the CPU a recording needs: frames taken
  /// while a session records do not measure it, unless gravityWhileRecording. Returns the
  /// request's id, which its CameraCheckResult carries.
  uint64_t beginCameraCheck(std::shared_ptr<const SceneReference> reference, int frames,
                            bool gravityWhileRecording = false);

  /// The camera is open and started (frames may not be arriving yet: see CaptureCallbacks).
  bool cameraStreaming() const { return streaming_.load(); }
  /// The capture thread went round its loop within the last few seconds.
  bool healthy(double now_s) const;
  CaptureStats stats() const;

 private:
  struct Stream;  // the capture thread's view of the camera between passes (capture_loop.cpp)
  struct CameraCheckCapture;  // a camera check's frames (capture_loop.cpp)
  void run();
  void tryOpen(Stream& stream);
  void readFrame(Stream& stream, hal::Frame& frame, const std::string& recordingDir);
  void endRun();
  void applyRequests();
  void lose(const std::string& reason);
  void reportDown(const std::string& reason);
  void sampleFrame(const hal::Frame& frame, int64_t session, const std::string& recordingDir,
                   double now);
  void calibrateFrame(const hal::Frame& frame, double now);
  void cameraCheckFrame(const hal::Frame& frame);
  void runChecks();
  CameraCheckResult evaluateCheck(CameraCheckCapture& check);
  GravityMeasurement timedGravity(const std::vector<hal::Frame>& frames,
                                  const hal::CameraInfo& camera, const std::string& span,
                                  double* cost_s = nullptr);

  CameraMaker makeCamera_;
  SamplerMaker makeSampler_;
  SampleWriter& writer_;
  CaptureSettings settings_;
  CaptureCallbacks callbacks_;

  std::unique_ptr<hal::Camera> camera_;
  std::unique_ptr<FrameSampler> sampler_;
  struct Recording;
  std::unique_ptr<Recording> recording_;
  struct Calibration;
  std::unique_ptr<Calibration> calibration_;  // capture thread: the calibration under way
  std::unique_ptr<CameraCheckCapture> check_;  // capture thread: the camera check under way

  mutable std::mutex mutex_;
  std::condition_variable acknowledged_;
  int64_t requestedSession_ = 0;  // 0 = none
  std::string requestedRecordingDir_;
  uint64_t requestGeneration_ = 0;
  uint64_t appliedGeneration_ = 0;
  int64_t activeSession_ = 0;  // capture thread's view
  uint64_t activeSessionFrames_ = 0;
  uint64_t lastSessionFrames_ = 0;
  CaptureStats stats_;
  // A calibration request: requested, side, duration; applied with the session requests.
  bool calibrationRequested_ = false;
  algo::Side calibrationSide_ = algo::Side::Right;
  double calibrationDuration_s_ = 0;
  // A camera check request (reference null: none).
  bool checkRequested_ = false;
  std::shared_ptr<const SceneReference> checkReference_;
  int checkFrames_ = 0;
  bool checkGravityWhileRecording_ = false;
  uint64_t checkId_ = 0;  // the newest request's

  // Capture thread only.
  bool justLost_ = false;       // the reopen that fails right after a loss is not news
  bool upReported_ = false;     // cameraUp said, no cameraDown since
  bool everReported_ = false;   // the first word (up or down) went out
  std::string lastDownReason_;  // the last cameraDown reason (or swallowed failure)
  std::atomic<bool> stopping_{false};
  std::atomic<bool> streaming_{false};
  std::atomic<double> heartbeat_s_{0};
  std::thread thread_;

  // The check thread: at most one captured check waits (the loop asks for the next one
  // only after the answer), under checkMutex_.
  std::mutex checkMutex_;
  std::condition_variable checkWake_;
  std::unique_ptr<CameraCheckCapture> checkToEvaluate_;
  bool checkStopping_ = false;
  std::thread checkThread_;
};

}  // namespace armcap::daemon
