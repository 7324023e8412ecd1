// The appliance: init in order, the event loop's handlers, tear down in reverse.
#include <armcap/daemon/appliance.h>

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

  bool ready = false;  // READY=1 sent
  bool stopping = false;
  int64_t sessionId = 0;
  double sessionStarted_s = 0;
  std::string cameraDescription = "not opened yet";
  std::string lastStatusLine;
  double modeSince_s = monotonicSeconds();
  hal::ApplianceMode ledMode = hal::ApplianceMode::Starting;
  bool watchdogStarved = false;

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
      if (t.startSession) answer.sessionId = startSession(event);
      if (t.next != before)
        logInfo("state %s -> %s (%s)", boxStateName(before), boxStateName(t.next),
                sessionEventName(event));
    }
    if (machine.state() != before) modeSince_s = monotonicSeconds();
    refreshStatus();
    if (reply) reply(answer);
  }

  int64_t startSession(SessionEvent cause) {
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
      return sessionId;
    } catch (const StorageError& e) {
      // Cannot store anything: say so and return to idle rather than record into nothing.
      logError("cannot start a session: %s", e.what());
      setStorageError(e.what());
      sessionId = 0;
      machine.handle(SessionEvent::StopRequest);
      return 0;
    }
  }

  void stopSession(EndReason reason, bool cutShort) {
    if (sessionId == 0) return;
    const int64_t id = sessionId;
    const uint64_t frames = capture->endSession();
    writer->flush();  // every sample of the session is committed before it is closed
    sessionId = 0;
    if (jobs) jobs->setRecording(false);
    try {
      storage->finishSession(id, reason, cutShort);
      storage->enqueueJob(id);
      const auto info = storage->session(id);
      logInfo("session %lld stopped (%s%s): %llu frames, %lld samples, %.1f s; queued",
              static_cast<long long>(id), endReasonName(reason), cutShort ? ", cut short" : "",
              static_cast<unsigned long long>(frames),
              static_cast<long long>(info ? info->sampleCount : 0), info ? info->duration_s : 0.0);
    } catch (const StorageError& e) {
      logError("session %lld: cannot close it: %s (restart recovery will)",
               static_cast<long long>(id), e.what());
      setStorageError(e.what());
    }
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
    if (jobs && !stopping) jobs->tick(localMinuteOfDay(), machine.state() == BoxState::Recording);
    const SampleWriterStats ws = writer->stats();
    if (ws.failures > 0 && !ws.lastError.empty()) setStorageError(ws.lastError);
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
    const bool captureOk = capture && capture->healthy(now);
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
      s.queue = storage->queueLength();
    } catch (const StorageError& e) {
      s.storageOk = false;
      s.storageError = e.what();
    }
    s.version = kVersion;
    s.uptime_s = monotonicSeconds() - started_s;
    s.cameraOk = machine.cameraAvailable();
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

  int run();
};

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

  // 2. Storage: without it nothing can be kept, so it is the one fatal failure.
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
    logError("storage: %s", e.what());
    notifier.status(std::string("cannot open the database: ") + e.what());
    return 1;
  }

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

  // 5. The job thread (low priority) with the trajectory stage.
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

  // 6. The capture thread; READY=1 follows its first word on the camera (up or missing).
  const CameraSettings cameraSettings = cameraSettingsFrom(config.camera);
  std::shared_ptr<const ProtocolScene> truthScene;
  if (config.camera.backend == "sim") {
    try {
      truthScene = makeProtocolScene(cameraSettings.sim);  // same settings: the camera's scene
    } catch (const std::exception& e) {
      logError("camera: %s", e.what());
      return 1;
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

  // 7. Timers: the scheduler tick, the LEDs (4 Hz blink needs 8 Hz), the watchdog.
  loop.addTimer(0.5, true, [this] { tick(); });
  loop.addTimer(0.0625, true, [this] { renderLeds(); });
  if (notifier.watchdogInterval_s() > 0)
    loop.addTimer(notifier.watchdogInterval_s() / 2, true, [this] { feedWatchdog(); });

  const int rc = loop.run();

  // Tear down in reverse.
  capture->stop();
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
