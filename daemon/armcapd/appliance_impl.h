// Appliance::Impl, shared by the files that implement it (private to daemon/armcapd):
//   appliance.cpp               the public face, the state machine's plumbing, sessions, tick
//   appliance_startup.cpp       init in order (storage, GPIO, jobs, capture), tear down in reverse
//   appliance_status.cpp        LEDs, watchdog, GET /api/v1/status and the systemd status line
//   appliance_storage_full.cpp  a full disk: stop recording, wait in Fault, probe for space
//   appliance_calibration.cpp   the long press, the calibration capture, the mounting files
//   appliance_camera_check.cpp  "camera moved": the still scene's reference and its checks
#pragma once

#include <armcap/daemon/appliance.h>

#include "disk_reserve.h"

#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/capture_loop.h>
#include <armcap/daemon/job_runner.h>
#include <armcap/daemon/mounting.h>
#include <armcap/daemon/notify.h>
#include <armcap/daemon/process_pipeline.h>
#include <armcap/daemon/sample_writer.h>
#include <armcap/daemon/settings.h>
#include <armcap/daemon/storage.h>
#include <armcap/hal/gpio.h>
#include <armcap/hal/leds.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace armcap::daemon {

// Room kept for closing a session on a full disk: closing and queueing write a few 4 KiB
// pages; a MiB leaves ample margin for WAL frames and the job row (disk_reserve.h).
inline constexpr int64_t kReserveBytes = 1 << 20;

/// CLOCK_REALTIME in seconds since 1970 (session start times, calibration times).
double wallClockUnix();

/// [camera] of the configuration as makeCamera()'s settings (freenect: device as its index).
CameraSettings cameraSettingsFrom(const CameraConfig& c);
/// [jobs] of the configuration as the job runner's settings.
JobRunnerSettings jobSettingsFrom(const DaemonConfig& c);
/// [gpio] of the configuration as the GPIO backend's settings.
hal::GpioConfig gpioConfigFrom(const GpioConfig& c);
/// The processing tables of the configuration file ([pipeline], [subject], [markers], ...,
/// read by the same key table as `armcap process --config`), the markers' side from [subject].
ProcessSettings pipelineSettingsFrom(const Settings& s);

/// Threads: every member function runs on the event loop's thread; `pipeline` is shared
/// with the job and capture threads under settingsMutex, `snapshot` with status() readers
/// under statusMutex.
struct Appliance::Impl {
  DaemonConfig config;
  std::string configPath;
  const double started_s = monotonicSeconds();

  EventLoop loop;
  Notifier notifier;
  SessionMachine machine{false, "camera not opened yet"};

  // Shared with the job and capture threads: settings that SIGHUP may replace.
  std::mutex settingsMutex;
  ProcessSettings pipeline;

  std::unique_ptr<Storage> storage;  // the loop thread's connection
  std::unique_ptr<SampleWriter> writer;
  std::unique_ptr<hal::Gpio> gpio;
  std::unique_ptr<JobRunner> jobs;
  std::atomic<bool> jobsStopping{false};
  std::function<void()> reloadHook;  // after each SIGHUP's reload (the API's token)  // set before jobs stop: a cancel then is not a recording
  std::unique_ptr<CaptureLoop> capture;
  std::unique_ptr<DiskReserve> reserve;  // with storage: room to close a session on a full disk

  bool ready = false;  // READY=1 sent
  bool stopping = false;
  int64_t sessionId = 0;
  double sessionStarted_s = 0;
  std::string cameraDescription = "not opened yet";
  std::string lastStatusLine;
  double modeSince_s = monotonicSeconds();
  hal::ApplianceMode ledMode = hal::ApplianceMode::Starting;
  bool watchdogStarved = false;

  // Storage faults (loop thread).
  uint64_t writerFailuresSeen = 0;
  uint64_t writerFullFailuresSeen = 0;
  double nextSpaceProbe_s = 0;
  std::string lastSpaceShortage;  // logged once per distinct reason
  // A stopped session to mark closed; kept in `unclosed` when the closing write failed on
  // the full disk, and closed once space returns.
  struct ClosingSession {
    int64_t id = 0;
    EndReason reason = EndReason::None;
    bool cutShort = false;
    uint64_t frames = 0;  // captured in the session, for the log
  };
  std::optional<ClosingSession> unclosed;

  mutable std::mutex statusMutex;
  StatusSnapshot snapshot;

  // The mounting (loop thread; the pipeline's copy under settingsMutex).
  std::optional<Mounting> mounting;     // a good calibration in use, from mountingPath()
  std::optional<Mounting> lastAttempt;  // the newest attempt, from lastAttemptPath()
  double calibrationStarted_s = 0;
  std::optional<hal::CameraInfo> cameraInfo;  // the streaming camera's (cameraUp)
  // Gravity measured where the camera stands (camera checks while idle and not calibrated):
  // the mounting of sessions until a calibration.
  std::optional<GravityMeasurement> gravity;
  std::string gravityMeasuredAt;
  std::optional<double> buttonDownSince_s;  // a press in Idle not yet acted on
  bool longPressFired = false;              // ... and it started a calibration

  // "Camera moved" (loop thread): the reference of the mounting in use, the checks' state.
  std::shared_ptr<const SceneReference> sceneReference;  // null: none (not calibrated here)
  CameraCheckStatus cameraCheck;
  double nextCameraCheck_s = 0;
  bool cameraCheckPending = false;  // a check asked of the capture thread, not answered yet
  uint64_t cameraCheckId = 0;       // ... its id (CaptureLoop::beginCameraCheck)
  bool cameraCheckGravityOnly = false;  // ... and it only measures gravity (no reference)
  int cameraChecksOverThreshold = 0;  // consecutive checks above the threshold
  std::optional<MountingChoice> sessionMounting;  // the recording session's, once it started
  // The session started on the default mounting, before any gravity was measured: a check
  // measured gravity on its own frames (once per session).
  bool sessionGravityChecked = false;

  // appliance.cpp: events through the state machine, sessions, periodic work, signals.
  void handle(SessionEvent event, const std::string& detail = "",
              const std::function<void(const SessionReply&)>& reply = nullptr);
  void startSession(SessionEvent cause, SessionReply& answer);
  void stopSession(EndReason reason, bool cutShort);
  bool closeSession(const ClosingSession& s);
  void setStorageError(const std::string& error);
  void tick();
  void reload();
  void shutdown();

  // appliance_storage_full.cpp
  void enterStorageFull(const std::string& error);
  bool spaceToRecord(std::string& why);
  void probeSpace();
  void watchWriter();

  // appliance_calibration.cpp
  std::string mountingPath() const;      // STATE_DIR/mounting.json
  std::string lastAttemptPath() const;   // STATE_DIR/mounting-last-attempt.json
  void onButton(const hal::GpioEvents& events);
  void checkLongPress(double now_s);
  void startCalibration();
  void finishCalibration(Mounting m, const SceneReference& reference);
  void watchCalibration();
  void loadMountings();
  void applyMounting();
  std::string sessionMountingJson(const MountingChoice& choice) const;
  MountingChoice currentMounting();  // what a session starting now would record with
  MountingStatus mountingStatus();
  void keepGravity(const GravityMeasurement& measured, double cost_s);

  // appliance_camera_check.cpp
  std::string sceneReferencePath() const;  // STATE_DIR/scene-reference.json
  std::string cameraMovedPath() const;     // STATE_DIR/camera-moved.json (only while moved)
  void loadCameraCheck();
  void keepSceneReference(const SceneReference& reference);
  void scheduleCameraCheck(double now_s);
  void finishCameraCheck(const CameraCheckResult& result);
  bool sessionOnDefaultMounting() const;
  void giveGravityToSession();

  // appliance_status.cpp
  void renderLeds();          // button presses, then drawLeds() (the LED timer, the GPIO fd)
  hal::LedLevels drawLeds();  // the LEDs for ledMode now, set on the GPIO; returns them
  void feedWatchdog();
  void refreshStatus();
  void becomeReady();

  // appliance_startup.cpp
  bool openStorage();
  void openDatabase();
  void startJobs();
  bool startCapture();
  int run();
};

}  // namespace armcap::daemon
