// armcapd's start-up in order (signals, storage, pipeline settings, GPIO, the job and
// capture threads, timers), its run, and the tear-down in reverse (house style, after chrony).
#include "appliance_impl.h"

#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/log.h>
#include <armcap/daemon/session_processing.h>
#include <armcap/daemon/version.h>

#include <signal.h>

#include <filesystem>
#include <string>

namespace armcap::daemon {

CameraSettings cameraSettingsFrom(const CameraConfig& c) {
  CameraSettings s;
  s.backend = c.backend;
  s.realtime = c.realtime;
  s.sim.subject = c.subject;
  s.sim.seed = static_cast<uint64_t>(c.seed);
  s.sim.side = algo::parseSide(c.side).value_or(algo::Side::Right);  // loadConfig checked it
  s.sim.loop = true;  // a session may outlast one protocol pass
  s.sim.controlFifo = c.control;
  s.sim.mounting.tilt_deg = c.tiltDeg;
  s.sim.mounting.turn_deg = c.turnDeg;
  s.sim.mounting.roll_deg = c.rollDeg;
  s.sim.publishMounting = !c.hideMounting;
  s.sim.calibration.sheets.front().yaw_deg = c.sheetYawDeg;
  s.sim.calibration.sheets.front().lean_deg = c.sheetLeanDeg;
  s.replay.path = c.path;
  s.replay.loop = c.loop;
  s.openni2.uri = c.device;
  if (c.backend == "freenect" && !c.device.empty())
    s.freenect.deviceIndex = std::stoi(c.device);  // loadConfig checked: 1-3 digits
  return s;
}

hal::GpioConfig gpioConfigFrom(const GpioConfig& c) {
  hal::GpioConfig g;
  g.backend = c.backend;
  g.chip = c.chip;
  g.buttonLine = c.buttonLine;
  g.ledReadyLine = c.ledReadyLine;
  g.ledRecordingLine = c.ledRecordingLine;
  g.ledProcessingLine = c.ledProcessingLine;
  g.ledFaultLine = c.ledFaultLine;
  g.buttonActiveLow = c.buttonActiveLow;
  g.ledActiveLow = c.ledActiveLow;
  g.debounce_s = c.debounce_s;
  g.control = c.control;
  return g;
}

JobRunnerSettings jobSettingsFrom(const DaemonConfig& c) {
  JobRunnerSettings s;
  s.window = c.jobs.window;
  s.maxTries = c.jobs.maxTries;
  s.maxJobDuration_s = c.jobs.maxJobDuration_s;
  return s;
}

ProcessSettings pipelineSettingsFrom(const Settings& s) {
  ProcessSettings p = s.processing;
  p.markers.side = algo::parseSide(s.daemon.subject.side).value_or(algo::Side::Right);
  return p;
}

// Opens the database, recovers from an unclean stop and takes the disk reserve. A database
// that cannot be opened (corrupt, another application's, a newer armcapd's) is never
// touched: false, and the box stays up in Fault saying why, so that the clinic sees the
// fault LED and the dashboard's reason instead of a unit restarting in a loop.
bool Appliance::Impl::openStorage() {
  reserve =
      std::make_unique<DiskReserve>(config.storage.stateDir + "/armcap.reserve", kReserveBytes);
  try {
    std::filesystem::create_directories(config.storage.stateDir);
    try {
      openDatabase();
    } catch (const StorageError& e) {
      // The disk filled while armcapd was down: the reserve an earlier run left is the room
      // to open the database in (its WAL and index files) and recover; it is taken again
      // once space returns.
      if (!e.full() || !reserve->release()) throw;
      logWarning("storage: %s; opening it again in the room of the released reserve", e.what());
      writer.reset();
      storage.reset();
      openDatabase();
    }
  } catch (const std::exception& e) {
    writer.reset();
    storage.reset();
    logError("storage: %s; staying up in fault, the file is left as it is", e.what());
    setStorageError(e.what());
    // No camera is opened without a database: its "not opened yet" would only bury the reason.
    machine = SessionMachine(true);
    machine.handle(SessionEvent::StorageFailed, std::string("database refused: ") + e.what());
    cameraDescription = "not opened (no usable database)";
    return false;
  }
  std::string why;
  if (!spaceToRecord(why)) {
    logError("storage full at start: %s; recording waits until space returns", why.c_str());
    lastSpaceShortage = why;
    machine.handle(SessionEvent::StorageFailed, "storage full: " + why);
  }
  return true;
}

// The loop's connection (with crash recovery) and the sample writer's; throws StorageError.
void Appliance::Impl::openDatabase() {
  storage = std::make_unique<Storage>(config.databasePath());
  const RecoveryReport recovered = storage->recoverAfterCrash(config.jobs.maxTries);
  if (recovered.interruptedSessions + recovered.requeuedJobs + recovered.failedJobs > 0)
    logWarning(
        "recovered after an unclean stop: %d session(s) interrupted and queued, "
        "%d job(s) requeued, %d job(s) failed",
        recovered.interruptedSessions, recovered.requeuedJobs, recovered.failedJobs);
  SampleWriterSettings ws;
  ws.batchInterval_s = config.storage.batchInterval_s;
  ws.batchMaxSamples = config.storage.batchMaxSamples;
  writer = std::make_unique<SampleWriter>(config.databasePath(), ws);
  logInfo("database %s (schema %d, %d job(s) queued)", config.databasePath().c_str(),
          storage->schemaVersion(), storage->queueLength());
}

// 5. The job thread (low priority) with the trajectory stage.
void Appliance::Impl::startJobs() {
  const std::string workDir = config.storage.stateDir + "/processing";
  try {
    preparePrivateWorkDir(workDir);
  } catch (const std::exception& e) {
    logError("job: %s; processing fails until it can be", e.what());
  }
  jobs = std::make_unique<JobRunner>(
      config.databasePath(), jobSettingsFrom(config),
      [this, workDir](const SessionInfo& s, const std::vector<SampleRow>& rows,
                      const std::atomic<bool>& cancel) {
        TrajectorySettings settings;
        {
          std::lock_guard<std::mutex> lock(settingsMutex);
          settings = pipeline.trajectory;
        }
        logInfo("job: processing session %lld (%zu samples)", static_cast<long long>(s.id),
                rows.size());
        return makeSessionProcessor(config.databasePath(), workDir, settings)(s, rows, cancel);
      },
      [this](const JobInfo&) { loop.post([this] { handle(SessionEvent::JobStarted); }); },
      [this](const JobInfo& job, const JobOutcome& outcome, bool cancelled) {
        if (cancelled)
          logInfo("job %lld (session %lld) cancelled: %s; requeued",
                  static_cast<long long>(job.id), static_cast<long long>(job.sessionId),
                  jobsStopping ? "armcapd is stopping" : "a recording started");
        else if (outcome.succeeded)
          logInfo("job %lld: session %lld processed", static_cast<long long>(job.id),
                  static_cast<long long>(job.sessionId));
        else
          logWarning("job %lld: session %lld failed (try %d, now %s): %s",
                     static_cast<long long>(job.id), static_cast<long long>(job.sessionId),
                     job.tries, jobStateName(job.state), outcome.error.c_str());
        loop.post([this] { handle(SessionEvent::JobFinished); });
      });
}

// 6. The capture thread; READY=1 follows its first word on the camera (up or missing).
// False when the simulated camera's scene cannot be built (a configuration error).
bool Appliance::Impl::startCapture() {
  const CameraSettings cameraSettings = cameraSettingsFrom(config.camera);
  std::shared_ptr<const ProtocolScene> truthScene;
  if (config.camera.backend == "sim") {
    try {
      truthScene = makeProtocolScene(cameraSettings.sim);  // same settings: the camera's scene
    } catch (const std::exception& e) {
      logError("camera: %s", e.what());
      return false;
    }
  }
  CaptureSettings cs;
  cs.reconnectInterval_s = config.camera.reconnectInterval_s;
  cs.stallTimeout_s = config.camera.stallTimeout_s;
  CaptureCallbacks callbacks;
  callbacks.cameraUp = [this](const hal::CameraInfo& info) {
    const std::string description = info.backend + " (" + info.device + ")";
    loop.post([this, description, info] {
      cameraDescription = description;
      cameraInfo = info;
      logInfo("camera: streaming from %s", description.c_str());
      handle(SessionEvent::CameraRestored);
      becomeReady();
    });
  };
  callbacks.cameraDown = [this](const std::string& reason) {
    loop.post([this, reason] {
      logWarning("camera: %s; retrying every %.0f s", reason.c_str(),
                 config.camera.reconnectInterval_s);
      handle(SessionEvent::CameraLost, reason);
      becomeReady();
    });
  };
  callbacks.sessionStarted = [this](int64_t id, const MountingChoice& choice) {
    loop.post([this, id, choice] {
      try {
        storage->setBodyFromCamera(id, choice.bodyFromCamera);
        storage->setSessionMounting(id, sessionMountingJson(choice));
        if (id == sessionId) sessionMounting = choice;
      } catch (const StorageError& e) {
        logError("session %lld: %s", static_cast<long long>(id), e.what());
      }
    });
  };
  callbacks.calibrationFinished = [this](const Mounting& m, const SceneReference& reference) {
    loop.post([this, m, reference] { finishCalibration(m, reference); });
  };
  callbacks.cameraChecked = [this](const CameraCheckResult& result) {
    loop.post([this, result] { finishCameraCheck(result); });
  };
  callbacks.recordingFailed = [](int64_t id, const std::string& error) {
    logError("session %lld: images not kept: %s", static_cast<long long>(id), error.c_str());
  };
  capture = std::make_unique<CaptureLoop>([cameraSettings] { return makeCamera(cameraSettings); },
                                          [this, truthScene](const hal::CameraInfo& info) {
                                            MarkerPipelineSettings markers;
                                            {
                                              std::lock_guard<std::mutex> lock(settingsMutex);
                                              markers = pipeline.markers;
                                            }
                                            return makeTrackingSampler(info, markers, truthScene);
                                          },
                                          *writer, cs, callbacks);
  capture->start();
  return true;
}

int Appliance::Impl::run() {
  setLogLevel(parseLogLevel(config.log.level));
  logInfo("armcapd %s starting (camera %s, gpio %s, state %s, jobs %s)", kVersion,
          config.camera.backend.c_str(), config.gpio.backend.c_str(),
          config.storage.stateDir.c_str(), config.jobs.schedule.c_str());

  // 1. Signals first, blocked before any thread starts so only the signalfd sees them.
  loop.addSignal(SIGTERM, [this] { shutdown(); });
  loop.addSignal(SIGINT, [this] { shutdown(); });
  loop.addSignal(SIGHUP, [this] { reload(); });
  ::signal(SIGPIPE, SIG_IGN);

  // 2. Storage; without a usable database the box runs on in Fault, with no threads.
  const bool haveStorage = openStorage();

  // 3. Pipeline settings (the same file's [pipeline], [markers], ... tables).
  try {
    Settings settings{config, {}};
    if (!configPath.empty()) settings.processing = loadSettings(configPath).processing;
    pipeline = pipelineSettingsFrom(settings);
  } catch (const std::exception& e) {
    logError("%s", e.what());
    return 1;
  }
  if (haveStorage) loadMountings();

  // 4. Button and LEDs: a problem is logged and the box runs without them.
  {
    auto made = hal::createGpio(gpioConfigFrom(config.gpio));
    if (!made) {
      logError("gpio: %s; running without button and LEDs", made.status().message().c_str());
    } else {
      gpio = std::move(made.value());
      const hal::Status opened = gpio->open();
      if (!opened) {
        logError("gpio: %s; running without button and LEDs", opened.message().c_str());
        gpio.reset();
      } else {
        logInfo("gpio: %s", gpio->describe().c_str());
        if (gpio->eventFd() >= 0) loop.addReadable(gpio->eventFd(), [this] { renderLeds(); });
      }
    }
  }

  // 5.-6. Without a database there is nothing to process or record: READY=1 says so at once
  // (posted, so that it follows the REST API's start, the loop's first command).
  if (!haveStorage) {
    loop.post([this] { becomeReady(); });
  } else {
    startJobs();
    if (!startCapture()) return 1;
  }

  // The first status before the API can answer (its start is the loop's first command):
  // otherwise a client polling /api/v1/status saw StatusSnapshot's defaults ("idle", no
  // version) and got 409 "camera not opened yet" on start.
  refreshStatus();

  // 7. Timers: the scheduler tick, the LEDs (4 Hz blink needs 8 Hz), the watchdog.
  loop.addTimer(0.5, true, [this] { tick(); });
  loop.addTimer(0.0625, true, [this] { renderLeds(); });
  if (notifier.watchdogInterval_s() > 0)
    loop.addTimer(notifier.watchdogInterval_s() / 2, true, [this] { feedWatchdog(); });

  const int rc = loop.run();

  // Tear down in reverse.
  if (capture) capture->stop();
  jobsStopping = true;
  jobs.reset();  // cancels a running job: it is requeued
  writer.reset();
  if (gpio) {
    if (gpio->eventFd() >= 0) loop.removeFd(gpio->eventFd());
    gpio->close();
  }
  logInfo("stopped");
  return rc == 0 ? 0 : 1;
}

}  // namespace armcap::daemon
