// The appliance's public face and its event loop's handlers: every event through the session
// state machine, sessions opened and closed, the periodic tick, SIGHUP and SIGTERM. The rest
// of Appliance::Impl is in the files appliance_impl.h lists.
#include "appliance_impl.h"

#include <armcap/daemon/log.h>

#include <time.h>

#include <fstream>
#include <sstream>

namespace armcap::daemon {

double wallClockUnix() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

namespace {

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

}  // namespace

void Appliance::Impl::handle(SessionEvent event, const std::string& detail,
                             const std::function<void(const SessionReply&)>& reply) {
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
    if (t.stopCalibration && capture) {
      capture->cancelCalibration();
      logWarning("calibration abandoned (%s); the previous mounting stays in use",
                 sessionEventName(event));
    }
    if (t.startCalibration) startCalibration();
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
void Appliance::Impl::startSession(SessionEvent cause, SessionReply& answer) {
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
    sessionMounting.reset();
    sessionGravityChecked = false;
    nextCameraCheck_s = 0;  // a check on the session's first frames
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

void Appliance::Impl::stopSession(EndReason reason, bool cutShort) {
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
bool Appliance::Impl::closeSession(const ClosingSession& s) {
  try {
    storage->finishSession(s.id, s.reason, s.cutShort);
    storage->enqueueJob(s.id);
    unclosed.reset();
    const auto info = storage->session(s.id);
    logInfo("session %lld stopped (%s%s): %llu frames, %lld samples, %.1f s; queued",
            static_cast<long long>(s.id), endReasonName(s.reason), s.cutShort ? ", cut short" : "",
            static_cast<unsigned long long>(s.frames),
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

void Appliance::Impl::setStorageError(const std::string& error) {
  std::lock_guard<std::mutex> lock(statusMutex);
  snapshot.storageOk = error.empty();
  snapshot.storageError = error;
}

void Appliance::Impl::tick() {
  if (sessionId != 0 && monotonicSeconds() - sessionStarted_s >= config.session.maxDuration_s)
    handle(SessionEvent::MaxDuration);
  // A full storage holds the queue too: a job would only fail to store its results and use
  // up its tries.
  if (jobs && !stopping)
    jobs->tick(localMinuteOfDay(), machine.state() == BoxState::Recording ||
                                       machine.state() == BoxState::Calibrating ||
                                       !machine.storageAvailable());
  watchCalibration();
  scheduleCameraCheck(monotonicSeconds());
  if (writer) watchWriter();
  if (storage && !machine.storageAvailable()) probeSpace();
  refreshStatus();
}

void Appliance::Impl::reload() {
  logInfo("SIGHUP: re-reading %s", configPath.c_str());
  if (configPath.empty()) return;
  try {
    const Settings fresh = loadSettings(configPath);
    Settings running;
    running.daemon = config;
    {
      std::lock_guard<std::mutex> lock(settingsMutex);
      running.processing = pipeline;
    }
    const std::string restart = applyLiveSettings(running, fresh);
    config = running.daemon;
    {
      std::lock_guard<std::mutex> lock(settingsMutex);
      pipeline = pipelineSettingsFrom(running);
    }
    applyMounting();  // the fresh settings carry none, and [subject] side may have changed
    setLogLevel(parseLogLevel(config.log.level));
    if (jobs) jobs->setSettings(jobSettingsFrom(config));
    if (writer) writer->setBatching(config.storage.batchInterval_s, config.storage.batchMaxSamples);
    if (!restart.empty())
      logWarning("configuration: %s changed but need a restart; kept the running values",
                 restart.c_str());
    logInfo("configuration reloaded");
  } catch (const std::exception& e) {
    logError("configuration not reloaded: %s", e.what());
  }
  if (reloadHook) reloadHook();
}

void Appliance::Impl::shutdown() {
  if (stopping) return;
  stopping = true;
  notifier.stopping("stopping");
  logInfo("stopping");
  handle(SessionEvent::Shutdown);  // an open session is closed, kept and queued
  loop.stop();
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
      } else if (session->samplesRemoved) {
        answer.reason = "session " + std::to_string(sessionId) +
                        ": its samples were removed after the clinic hub confirmed it holds them"
                        " ([storage] retention_days): process it from the hub's copy";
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

void Appliance::requestCalibration(std::function<void(const SessionReply&)> reply) {
  impl_->loop.post([this, reply] { impl_->handle(SessionEvent::CalibrationRequest, "", reply); });
}

std::optional<std::string> Appliance::mountingFileText() const {
  std::ifstream in(impl_->mountingPath(), std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void Appliance::post(std::function<void()> fn) { impl_->loop.post(std::move(fn)); }

void Appliance::postAfter(double delay_s, std::function<void()> fn) {
  impl_->loop.addTimer(delay_s, false, std::move(fn));  // one-shot: removed once it fired
}

void Appliance::onReload(std::function<void()> fn) { impl_->reloadHook = std::move(fn); }

void Appliance::requestShutdown() {
  impl_->loop.post([this] { impl_->shutdown(); });
}

}  // namespace armcap::daemon
