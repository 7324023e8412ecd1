// armcapd as an object: the loop, the threads and the session state machine, wired together.
#pragma once

#include <armcap/daemon/config.h>
#include <armcap/daemon/event_loop.h>
#include <armcap/daemon/session_machine.h>

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <limits>
#include <optional>
#include <string>

namespace armcap::daemon {

/// What GET /api/v1/status shows; a copy, consistent at one instant of the loop.
/// "Camera moved": the checks of the camera against the still scene kept at calibration.
struct CameraCheckStatus {
  /// "no reference (not calibrated)", "not checked yet", "ok", "not measured" (the last
  /// check could not tell: reason), or kCameraMoved (stays until a new calibration).
  std::string status = "no reference (not calibrated)";
  bool moved = false;
  double movedAngle_deg = std::numeric_limits<double>::quiet_NaN();  ///< when it was found
  std::string movedAt;  ///< ISO 8601 UTC of the check that found it
  double lastAngle_deg = std::numeric_limits<double>::quiet_NaN();  ///< the last measured (depth)
  /// The last check's change of gravity against the calibration's (NaN: not compared).
  double lastGravityChange_deg = std::numeric_limits<double>::quiet_NaN();
  std::string lastCheckedAt;
  std::string lastReason;  ///< the last check's one line (depth, then gravity)
};

/// What every output says of a camera that turned since its calibration.
inline constexpr const char* kCameraMoved = "camera moved: calibrate again";

/// The camera's mounting the sessions use (STATE_DIR/mounting.json) and the last attempt.
struct MountingStatus {
  bool calibrated = false;  ///< MountingChoice::calibrated() of the mounting a session gets now
  std::string kind;         ///< mountingKindName(): "calibration", "gravity", "camera", "default"
  std::string source;       ///< MountingChoice::source
  std::string status;       ///< MountingChoice::status(), or kCameraMoved
  /// Of the mounting in use: the calibration's, or the gravity measurement's ("" for none).
  /// Gravity: tilt_deg and roll_deg are the measured ones (roll NaN when not measured).
  std::string measuredAt;
  double tilt_deg = std::numeric_limits<double>::quiet_NaN();
  double roll_deg = std::numeric_limits<double>::quiet_NaN();
  double yaw_deg = std::numeric_limits<double>::quiet_NaN();
  std::string verdict;  ///< "good" for the mounting in use
  std::string reason;
  double spread_deg = std::numeric_limits<double>::quiet_NaN();
  int framesUsed = 0;
  /// The newest calibration attempt, good or not ("" = never calibrated here).
  std::string lastAttemptAt;
  std::string lastAttemptVerdict;
  std::string lastAttemptReason;
  CameraCheckStatus cameraCheck;
};

struct StatusSnapshot {
  /// boxStateName(): "idle" | "recording" | "processing" | "fault" | "calibrating"
  std::string state = "idle";
  std::string fault;           ///< why, in fault
  std::array<bool, 4> leds{};  ///< ready, recording, processing, fault (hal::Led order)
  int queue = 0;               ///< jobs queued or running
  std::string version;
  double uptime_s = 0;
  bool cameraOk = false;
  std::string camera;  ///< backend and device, or why it is missing
  bool storageOk = true;
  std::string storageError;  ///< last database error, "" when fine
  int64_t sessionId = 0;     ///< the recording session, 0 when not recording
  double sessionElapsed_s = 0;
  uint64_t framesCaptured = 0;      ///< since start, all sessions
  uint64_t samplesDropped = 0;      ///< writer queue full (should stay 0)
  uint64_t framesWrongSize = 0;     ///< dropped: size differs from the intrinsics
  uint64_t framesGarbageDepth = 0;  ///< depth was noise: tracked without 3D
  MountingStatus mounting;
};

/// The answer to a start/stop request (REST: 200/201 with the id, or 409 with the reason).
struct SessionReply {
  bool accepted = false;
  std::string reason;  ///< when refused
  int64_t sessionId = 0;
  /// Refused because the daemon runs without a database (it refused the file): REST 503.
  bool unavailable = false;
};

/// The daemon. Init in order in run(), tear down in reverse (house style, after chrony).
///
/// Threads: construct and run() on the main thread, which becomes the event loop; status()
/// and the request functions from any thread (the REST API's): they post to the loop.
class Appliance {
 public:
  /// configPath is re-read on SIGHUP ("" = keep the given config).
  Appliance(DaemonConfig config, std::string configPath);
  ~Appliance();
  Appliance(const Appliance&) = delete;
  Appliance& operator=(const Appliance&) = delete;

  /// Runs until SIGTERM/SIGINT (or requestShutdown); returns the exit code.
  int run();

  StatusSnapshot status() const;
  /// POST /api/v1/sessions/start and /stop: reply runs on the loop thread.
  void requestStart(std::function<void(const SessionReply&)> reply);
  void requestStop(std::function<void(const SessionReply&)> reply);
  /// Queues a stored session for processing now (POST .../process); reply on the loop.
  void requestProcess(int64_t sessionId, std::function<void(const SessionReply&)> reply);
  /// Posts fn to the event loop (REST handlers use this instead of touching state).
  /// Starts a calibration as a long press of the button does (refused while recording,
  /// processing, calibrating or in fault, with the reason).
  void requestCalibration(std::function<void(const SessionReply&)> reply);
  /// The mounting file sessions use (STATE_DIR/mounting.json) as it is, nullopt when there
  /// is none. Any thread: the file is replaced atomically.
  std::optional<std::string> mountingFileText() const;

  void post(std::function<void()> fn);
  /// Runs fn on the event loop once, delay_s (> 0) from now (monotonic): a retry later, such
  /// as the REST API's start. Loop thread only (from a posted command or a loop callback).
  void postAfter(double delay_s, std::function<void()> fn);
  /// fn runs on the event loop after each SIGHUP's re-reading of the configuration (the REST
  /// API re-reads its token then). Before run().
  void onReload(std::function<void()> fn);
  void requestShutdown();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace armcap::daemon
