// The appliance: init in order, the event loop's handlers, tear down in reverse.
#include <armcap/daemon/appliance.h>

#include "disk_reserve.h"

#include <armcap/daemon/camera_factory.h>
#include <armcap/daemon/capture_loop.h>
#include <armcap/daemon/job_runner.h>
#include <armcap/daemon/log.h>
#include <armcap/daemon/notify.h>
#include <armcap/daemon/process_pipeline.h>
#include <armcap/daemon/sample_writer.h>
#include <armcap/daemon/session_processing.h>
#include <armcap/daemon/storage.h>
#include <armcap/daemon/version.h>
#include <armcap/hal/gpio.h>
#include <armcap/hal/leds.h>

#include <signal.h>
#include <time.h>

#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>

namespace armcap::daemon {

namespace {

// Room kept for closing a session on a full disk: closing and queueing write a few 4 KiB
// pages; a MiB leaves ample margin for WAL frames and the job row (disk_reserve.h).
constexpr int64_t kReserveBytes = 1 << 20;
// Free room, beyond the reserve, before recording may start again after the disk was full:
// about two minutes of samples, so that a press does not start a session that fills it at once.
constexpr int64_t kMinFreeToRecord_bytes = 1 << 20;
// How often a full storage is probed for returned space.
constexpr double kSpaceProbeInterval_s = 2.0;

double wallClockUnix() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

CameraSettings cameraSettingsFrom(const CameraConfig& c) {
  CameraSettings s;
  s.backend = c.backend;
  s.realtime = c.realtime;
  s.sim.subject = c.subject;
  s.sim.seed = static_cast<uint64_t>(c.seed);
  s.sim.side = c.side == "left" ? algo::Side::Left : algo::Side::Right;
  s.sim.loop = true;  // a session may outlast one protocol pass
  s.sim.controlFifo = c.control;
  s.replay.path = c.path;
  s.openni2.uri = c.device;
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
  g.control = c.control;
  return g;
}

SubjectRow subjectRowFrom(const SubjectConfig& c) {
  SubjectRow s;
  s.side = c.side;
  s.upperArmLength_m = c.upperArmLength_m;
  s.forearmLength_m = c.forearmLength_m;
  s.height_m = c.height_m;
  s.mass_kg = c.mass_kg;
  s.sex = c.sex;
  return s;
}

JobRunnerSettings jobSettingsFrom(const DaemonConfig& c) {
  JobRunnerSettings s;
  s.window = c.jobs.window;
  s.maxTries = c.jobs.maxTries;
  s.maxJobDuration_s = c.jobs.maxJobDuration_s;
  return s;
}

// The pipeline's sections of the same file ([pipeline], [subject], [markers], ...), read by
// the loader `armcap process --config` uses, so both programs agree on every key.
ProcessSettings pipelineSettingsFrom(const std::string& configPath, const DaemonConfig& c) {
  ProcessSettings p;
  if (!configPath.empty()) loadProcessConfig(configPath, p);
  p.markers.side = c.subject.side == "left" ? algo::Side::Left : algo::Side::Right;
  return p;
}

hal::ApplianceMode modeFor(BoxState state) {
  switch (state) {
    case BoxState::Idle:
      return hal::ApplianceMode::Idle;
    case BoxState::Recording:
      return hal::ApplianceMode::Recording;
    case BoxState::Processing:
      return hal::ApplianceMode::Processing;
    case BoxState::Fault:
      return hal::ApplianceMode::Fault;
  }
  return hal::ApplianceMode::Fault;
}

}  // namespace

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

  // ---- state machine plumbing (loop thread) ----

  void handle(SessionEvent event, const std::string& detail = "",
              const std::function<void(const SessionReply&)>& reply = nullptr) {
    const BoxState before = machine.state();
    const Transition t = machine.handle(event, detail);
    SessionReply answer;
    answer.accepted = t.accepted;
    answer.reason = t.rejection;
    if (!t.accepted) {
      logInfo("%s refused: %s", sessionEventName(event), t.rejection.c_str());
    } else {
      if (t.stopSession) {
        answer.sessionId = sessionId;
        stopSession(t.endReason, t.cutShort);
      }
      if (t.cancelJob && jobs) jobs->cancel();
      if (t.startSession) startSession(event, answer);
      if (machine.state() != before)
        logInfo("state %s -> %s (%s)", boxStateName(before), boxStateName(machine.state()),
                sessionEventName(event));
    }
    if (machine.state() != before) modeSince_s = monotonicSeconds();
    refreshStatus();
    if (reply) reply(answer);
  }

  // Opens a session (answer gets its id); a database that refuses returns the box to idle,
  // or to Fault when the disk is full.
  void startSession(SessionEvent cause, SessionReply& answer) {
    try {
      const int64_t subjectId = storage->findOrAddSubject(subjectRowFrom(config.subject));
      sessionId = storage->createSession(subjectId, cameraDescription, wallClockUnix());
      std::string recordingDir;
      if (config.session.keepRecording) {
        recordingDir = config.recordingsPath() + "/session-" + std::to_string(sessionId);
        storage->setRecordingPath(sessionId, recordingDir);
      }
      if (jobs) jobs->setRecording(true);
      capture->beginSession(sessionId, recordingDir);
      sessionStarted_s = monotonicSeconds();
      logInfo("session %lld started (%s)", static_cast<long long>(sessionId),
              sessionEventName(cause));
      answer.sessionId = sessionId;
    } catch (const StorageError& e) {
      // Cannot store anything: say so rather than record into nothing.
      logError("cannot start a session: %s", e.what());
      setStorageError(e.what());
      sessionId = 0;
      answer.accepted = false;
      answer.reason = std::string("cannot start a session: ") + e.what();
      if (jobs) jobs->setRecording(false);
      if (e.full())
        enterStorageFull(e.what());
      else
        machine.handle(SessionEvent::StopRequest);
    }
  }

  void stopSession(EndReason reason, bool cutShort) {
    if (sessionId == 0) return;
    const int64_t id = sessionId;
    const uint64_t frames = capture->endSession();
    writer->flush();  // every sample of the session is committed (or refused) before it closes
    sessionId = 0;
    if (jobs) jobs->setRecording(false);
    if (reason == EndReason::StorageFull && reserve && reserve->held()) {
      // The disk is full: the reserve's room is what the closing writes below go into.
      reserve->release();
      logInfo("storage: released the %lld-byte reserve to close session %lld",
              static_cast<long long>(reserve->bytes()), static_cast<long long>(id));
    }
    closeSession({id, reason, cutShort, frames});
  }

  // Marks a stopped session queued and queues its job; false (kept in `unclosed`, retried
  // when space returns, else by restart recovery) when the database refuses.
  bool closeSession(const ClosingSession& s) {
    try {
      storage->finishSession(s.id, s.reason, s.cutShort);
      storage->enqueueJob(s.id);
      unclosed.reset();
      const auto info = storage->session(s.id);
      logInfo("session %lld stopped (%s%s): %llu frames, %lld samples, %.1f s; queued",
              static_cast<long long>(s.id), endReasonName(s.reason),
              s.cutShort ? ", cut short" : "", static_cast<unsigned long long>(s.frames),
              static_cast<long long>(info ? info->sampleCount : 0), info ? info->duration_s : 0.0);
      return true;
    } catch (const StorageError& e) {
      logError("session %lld: cannot close it: %s (retried when space returns, or at restart)",
               static_cast<long long>(s.id), e.what());
      setStorageError(e.what());
      unclosed = s;
      return false;
    }
  }

  // ---- a full disk (loop thread) ----

  // SQLite refused a write for want of room: stop recording (the session keeps every batch
  // committed before) and wait in Fault until probeSpace() finds room again.
  void enterStorageFull(const std::string& error) {
    if (!machine.storageAvailable()) return;  // already waiting for space
    logError("storage full: %s; recording stops until space returns", error.c_str());
    nextSpaceProbe_s = monotonicSeconds() + kSpaceProbeInterval_s;
    handle(SessionEvent::StorageFailed, "storage full: " + error);
  }

  // Space has returned when the reserve can be taken again and as much room again is free
  // beyond it. A real allocation rather than only a free-space figure, because quotas and
  // root-reserved blocks make statvfs promise room that a write may still not get.
  bool spaceToRecord(std::string& why) {
    if (!reserve->take(why)) return false;
    const int64_t free = freeBytesFor(config.storage.stateDir);
    if (free >= 0 && free < kMinFreeToRecord_bytes) {
      why = std::to_string(free / 1024) + " KiB free in " + config.storage.stateDir +
            " beyond the reserve; recording needs " +
            std::to_string(kMinFreeToRecord_bytes / 1024) + " KiB";
      return false;
    }
    return true;
  }

  void probeSpace() {
    const double now = monotonicSeconds();
    if (now < nextSpaceProbe_s) return;
    nextSpaceProbe_s = now + kSpaceProbeInterval_s;
    std::string why;
    if (!spaceToRecord(why)) {
      if (why != lastSpaceShortage) logWarning("storage: still full: %s", why.c_str());
      lastSpaceShortage = why;
      return;
    }
    lastSpaceShortage.clear();
    if (unclosed && !closeSession(*unclosed)) return;
    logInfo("storage: space returned; recording possible again");
    setStorageError("");
    handle(SessionEvent::StorageRestored);
  }

  // New failures of the sample writer: shown in the status; a full disk becomes a fault.
  void watchWriter() {
    const SampleWriterStats ws = writer->stats();
    if (ws.failures == writerFailuresSeen) return;
    writerFailuresSeen = ws.failures;
    setStorageError(ws.lastError);
    if (ws.fullFailures == writerFullFailuresSeen) return;
    writerFullFailuresSeen = ws.fullFailures;
    enterStorageFull(ws.lastError);
  }

  void setStorageError(const std::string& error) {
    std::lock_guard<std::mutex> lock(statusMutex);
    snapshot.storageOk = error.empty();
    snapshot.storageError = error;
  }

  // ---- periodic work (loop thread) ----

  void tick() {
    if (sessionId != 0 && monotonicSeconds() - sessionStarted_s >= config.session.maxDuration_s)
      handle(SessionEvent::MaxDuration);
    // A full storage holds the queue too: a job would only fail to store its results and use
    // up its tries.
    if (jobs && !stopping)
      jobs->tick(localMinuteOfDay(),
                 machine.state() == BoxState::Recording || !machine.storageAvailable());
    if (writer) watchWriter();
    if (storage && !machine.storageAvailable()) probeSpace();
    refreshStatus();
  }

  void renderLeds() {
    if (!gpio) return;
    hal::GpioEvents events;
    if (gpio->readEvents(events)) {
      for (size_t i = 0; i < events.presses.size(); ++i) handle(SessionEvent::ButtonPress);
      for (const std::string& line : events.ignored)
        logWarning("gpio: ignored input \"%s\"", line.c_str());
    }
    hal::ApplianceState state;
    state.mode = ledMode;
    state.since_s = modeSince_s;
    const hal::LedFrame frame = hal::renderLeds(state, monotonicSeconds());
    if (frame.levels != gpio->leds()) gpio->setLeds(frame.levels);
  }

  void feedWatchdog() {
    const double now = monotonicSeconds();
    // Without a database no capture thread runs: the loop answering is the progress then.
    const bool captureOk = !capture || capture->healthy(now);
    const bool jobsOk = !jobs || jobs->healthy(now);
    if (captureOk && jobsOk) {
      notifier.watchdog();
      watchdogStarved = false;
    } else if (!watchdogStarved) {
      watchdogStarved = true;
      logError("watchdog not fed: %s thread stopped making progress",
               captureOk ? "job" : "capture");
    }
  }

  void refreshStatus() {
    if (ready) ledMode = modeFor(machine.state());
    StatusSnapshot s;
    {
      std::lock_guard<std::mutex> lock(statusMutex);
      s = snapshot;
    }
    s.state = boxStateName(machine.state());
    s.fault = machine.faultReason();
    if (gpio) {
      const hal::LedLevels levels = gpio->leds();
      for (int i = 0; i < 4; ++i) s.leds[i] = levels[i];
    }
    try {
      if (storage) s.queue = storage->queueLength();
    } catch (const StorageError& e) {
      s.storageOk = false;
      s.storageError = e.what();
    }
    s.version = kVersion;
    s.uptime_s = monotonicSeconds() - started_s;
    s.cameraOk = capture && machine.cameraAvailable();
    s.camera = cameraDescription;
    s.sessionId = sessionId;
    s.sessionElapsed_s = sessionId ? monotonicSeconds() - sessionStarted_s : 0;
    if (capture) s.framesCaptured = capture->stats().framesRead;
    s.samplesDropped = writer ? writer->stats().dropped : 0;
    {
      std::lock_guard<std::mutex> lock(statusMutex);
      snapshot = s;
    }
    // A line a person can read in `systemctl status armcapd`.
    char line[256];
    if (machine.state() == BoxState::Recording)
      std::snprintf(line, sizeof line, "recording session %lld; %d job(s) queued",
                    static_cast<long long>(sessionId), s.queue);
    else if (machine.state() == BoxState::Fault)
      std::snprintf(line, sizeof line, "fault: %s; %d job(s) queued", s.fault.c_str(), s.queue);
    else
      std::snprintf(line, sizeof line, "%s; camera %s; %d job(s) queued",
                    boxStateName(machine.state()), cameraDescription.c_str(), s.queue);
    if (line != lastStatusLine) {
      lastStatusLine = line;
      if (ready) notifier.status(line);
    }
  }

  void becomeReady() {
    if (ready) return;
    refreshStatus();  // computes the status line without sending it
    ready = true;
    ledMode = modeFor(machine.state());
    modeSince_s = monotonicSeconds();
    notifier.ready(lastStatusLine);
    logInfo("ready: %s", lastStatusLine.c_str());
  }

  void reload() {
    logInfo("SIGHUP: re-reading %s", configPath.c_str());
    if (configPath.empty()) return;
    try {
      const DaemonConfig fresh = loadConfig(configPath);
      ProcessSettings freshPipeline = pipelineSettingsFrom(configPath, fresh);
      const std::string restart = applyLiveKeys(config, fresh);
      {
        std::lock_guard<std::mutex> lock(settingsMutex);
        pipeline = freshPipeline;
      }
      setLogLevel(parseLogLevel(config.log.level));
      if (jobs) jobs->setSettings(jobSettingsFrom(config));
      if (writer)
        writer->setBatching(config.storage.batchInterval_s, config.storage.batchMaxSamples);
      if (!restart.empty())
        logWarning("configuration: %s changed but need a restart; kept the running values",
                   restart.c_str());
      logInfo("configuration reloaded");
    } catch (const std::exception& e) {
      logError("configuration not reloaded: %s", e.what());
    }
  }

  void shutdown() {
    if (stopping) return;
    stopping = true;
    notifier.stopping("stopping");
    logInfo("stopping");
    handle(SessionEvent::Shutdown);  // an open session is closed, kept and queued
    loop.stop();
  }

  bool openStorage();
  void startJobs();
  bool startCapture();
  int run();
};

// Opens the database, recovers from an unclean stop and takes the disk reserve. A database
// that cannot be opened (corrupt, another application's, a newer armcapd's) is never
// touched: false, and the box stays up in Fault saying why, so that the clinic sees the
// fault LED and the dashboard's reason instead of a unit restarting in a loop.
bool Appliance::Impl::openStorage() {
  try {
    std::filesystem::create_directories(config.storage.stateDir);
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
  reserve =
      std::make_unique<DiskReserve>(config.storage.stateDir + "/armcap.reserve", kReserveBytes);
  std::string why;
  if (!spaceToRecord(why)) {
    logError("storage full at start: %s; recording waits until space returns", why.c_str());
    lastSpaceShortage = why;
    machine.handle(SessionEvent::StorageFailed, "storage full: " + why);
  }
  return true;
}

// 5. The job thread (low priority) with the trajectory stage.
void Appliance::Impl::startJobs() {
  jobs = std::make_unique<JobRunner>(
      config.databasePath(), jobSettingsFrom(config),
      [this](const SessionInfo& s, const std::vector<SampleRow>& rows,
             const std::atomic<bool>& cancel) {
        TrajectorySettings settings;
        {
          std::lock_guard<std::mutex> lock(settingsMutex);
          settings = pipeline.trajectory;
        }
        logInfo("job: processing session %lld (%zu samples)", static_cast<long long>(s.id),
                rows.size());
        return makeSessionProcessor(config.databasePath(), settings)(s, rows, cancel);
      },
      [this](const JobInfo&) { loop.post([this] { handle(SessionEvent::JobStarted); }); },
      [this](const JobInfo& job, const JobOutcome& outcome, bool cancelled) {
        if (cancelled)
          logInfo("job %lld (session %lld) cancelled: a recording started; requeued",
                  static_cast<long long>(job.id), static_cast<long long>(job.sessionId));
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
    loop.post([this, description] {
      cameraDescription = description;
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
  callbacks.sessionStarted = [this](int64_t id, const std::array<double, 9>& rotation) {
    loop.post([this, id, rotation] {
      try {
        storage->setBodyFromCamera(id, rotation);
      } catch (const StorageError& e) {
        logError("session %lld: %s", static_cast<long long>(id), e.what());
      }
    });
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

  // 3. Pipeline settings (the same file's [pipeline], [markers], ... sections).
  try {
    pipeline = pipelineSettingsFrom(configPath, config);
  } catch (const std::exception& e) {
    logError("%s", e.what());
    return 1;
  }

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

  // 7. Timers: the scheduler tick, the LEDs (4 Hz blink needs 8 Hz), the watchdog.
  loop.addTimer(0.5, true, [this] { tick(); });
  loop.addTimer(0.0625, true, [this] { renderLeds(); });
  if (notifier.watchdogInterval_s() > 0)
    loop.addTimer(notifier.watchdogInterval_s() / 2, true, [this] { feedWatchdog(); });

  const int rc = loop.run();

  // Tear down in reverse.
  if (capture) capture->stop();
  jobs.reset();  // cancels a running job: it is requeued
  writer.reset();
  if (gpio) {
    if (gpio->eventFd() >= 0) loop.removeFd(gpio->eventFd());
    gpio->close();
  }
  logInfo("stopped");
  return rc == 0 ? 0 : 1;
}

Appliance::Appliance(DaemonConfig config, std::string configPath)
    : impl_(std::make_unique<Impl>()) {
  impl_->config = std::move(config);
  impl_->configPath = std::move(configPath);
}

Appliance::~Appliance() = default;

int Appliance::run() { return impl_->run(); }

StatusSnapshot Appliance::status() const {
  std::lock_guard<std::mutex> lock(impl_->statusMutex);
  return impl_->snapshot;
}

void Appliance::requestStart(std::function<void(const SessionReply&)> reply) {
  impl_->loop.post([this, reply] { impl_->handle(SessionEvent::StartRequest, "", reply); });
}

void Appliance::requestStop(std::function<void(const SessionReply&)> reply) {
  impl_->loop.post([this, reply] { impl_->handle(SessionEvent::StopRequest, "", reply); });
}

void Appliance::requestProcess(int64_t sessionId, std::function<void(const SessionReply&)> reply) {
  impl_->loop.post([this, sessionId, reply] {
    SessionReply answer;
    if (!impl_->storage) {  // the database was refused at start
      answer.unavailable = true;
      answer.reason = impl_->machine.faultReason();
      if (reply) reply(answer);
      return;
    }
    try {
      const auto session = impl_->storage->session(sessionId);
      if (!session) {
        answer.reason = "no session " + std::to_string(sessionId);
      } else if (session->state == SessionState::Recording) {
        answer.reason = "session is still recording";
      } else {
        impl_->storage->enqueueJob(sessionId);
        answer.accepted = true;
        answer.sessionId = sessionId;
      }
    } catch (const StorageError& e) {
      answer.reason = e.what();
    }
    if (reply) reply(answer);
  });
}

void Appliance::post(std::function<void()> fn) { impl_->loop.post(std::move(fn)); }

void Appliance::requestShutdown() {
  impl_->loop.post([this] { impl_->shutdown(); });
}

}  // namespace armcap::daemon
