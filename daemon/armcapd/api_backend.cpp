// The REST API's view of armcapd: commands posted to the appliance's loop, its status copy.
#include <armcap/daemon/api_backend.h>

#include <armcap/daemon/api_recordings.h>
#include <armcap/daemon/log.h>
#include <armcap/daemon/storage.h>

#include "session_retention.h"

#include <chrono>
#include <future>
#include <memory>

namespace armcap::daemon {

namespace {

CommandReply fromSessionReply(const SessionReply& r) {
  CommandReply out;
  out.outcome = r.accepted      ? CommandOutcome::Accepted
                : r.unavailable ? CommandOutcome::Unavailable
                                : CommandOutcome::Conflict;
  out.reason = r.reason;
  out.sessionId = r.sessionId;
  return out;
}

class ApplianceApiBackend : public ApiBackend {
 public:
  ApplianceApiBackend(Appliance& appliance, std::string databasePath, std::string recordingsDir,
                      std::function<void()> onAcknowledged)
      : appliance_(appliance),
        databasePath_(std::move(databasePath)),
        recordingsDir_(std::move(recordingsDir)),
        onAcknowledged_(std::move(onAcknowledged)) {}

  void sessionsAcknowledged() override {
    if (onAcknowledged_) onAcknowledged_();
  }

  StatusSnapshot status() override { return appliance_.status(); }

  void startSession(CommandReplyFn reply) override {
    appliance_.requestStart([reply](const SessionReply& r) { reply(fromSessionReply(r)); });
  }

  void stopSession(CommandReplyFn reply) override {
    appliance_.requestStop([reply](const SessionReply& r) { reply(fromSessionReply(r)); });
  }

  void startCalibration(CommandReplyFn reply) override {
    appliance_.requestCalibration([reply](const SessionReply& r) { reply(fromSessionReply(r)); });
  }

  std::optional<std::string> calibration() override { return appliance_.mountingFileText(); }

  void processSession(int64_t sessionId, CommandReplyFn reply) override {
    appliance_.requestProcess(sessionId, [reply, sessionId](const SessionReply& r) {
      CommandReply out = fromSessionReply(r);
      // Appliance::requestProcess words an unknown id "no session N": that one is a 404.
      if (!r.accepted && r.reason == "no session " + std::to_string(sessionId))
        out.outcome = CommandOutcome::NotFound;
      out.sessionId = sessionId;
      reply(out);
    });
  }

  // Three steps, so that the loop is never blocked on the disk: unlinking a session's kept
  // images took 11 s for one minute of them (rm -rf of 3,600 files, 1.3 GB) on the loaded build
  // VM, and the loop feeds the watchdog (30 s) and serves the button. 1. on the loop: may the
  // session go, and where are its images; 2. here, on the HTTP worker: the images; 3. on the
  // loop: the row, checked again (processing may have started meanwhile). The images go
  // before the row: a folder that cannot be removed keeps the session for a retry, and a row
  // is never deleted while its images stay.
  void deleteSession(int64_t sessionId, CommandReplyFn reply) override {
    auto checked = std::make_shared<std::promise<Deletable>>();
    std::future<Deletable> answer = checked->get_future();
    appliance_.post([this, sessionId, checked] { checked->set_value(checkDeletable(sessionId)); });
    if (answer.wait_for(std::chrono::duration<double>(kLoopAnswer_s)) != std::future_status::ready)
      return reply({CommandOutcome::Unavailable, "armcapd did not answer", sessionId});
    const Deletable deletable = answer.get();
    if (deletable.refusal.outcome != CommandOutcome::Accepted) return reply(deletable.refusal);

    const RecordingRemoval removal =
        removeSessionRecording(deletable.recordingPath, recordingsDir_);
    const long long id = static_cast<long long>(sessionId);
    switch (removal.outcome) {
      case RecordingRemoval::Outcome::Outside:
        logWarning("api: session %lld not deleted: its recording %s", id, removal.error.c_str());
        return reply({CommandOutcome::Conflict,
                      "session " + std::to_string(id) + " kept: its recording " + removal.error +
                          ", which armcapd does not remove: remove it by hand, then delete again",
                      sessionId});
      case RecordingRemoval::Outcome::Failed:
        logError("api: session %lld not deleted: %s", id, removal.error.c_str());
        return reply({CommandOutcome::Failed,
                      "session " + std::to_string(id) + " kept: " + removal.error +
                          " (what was removed stays removed; delete again to retry)",
                      sessionId});
      case RecordingRemoval::Outcome::Removed:
        logInfo("api: session %lld: recording %s removed (%ju files and folders)", id,
                removal.folder.c_str(), removal.entries);
        break;
      case RecordingRemoval::Outcome::Absent:
        break;
    }
    const bool imagesRemoved = removal.outcome == RecordingRemoval::Outcome::Removed;
    appliance_.post([this, sessionId, imagesRemoved, reply] {
      CommandReply out = checkDeletable(sessionId).refusal;
      if (out.outcome == CommandOutcome::Accepted) {
        try {
          if (loopStorage_->deleteSession(sessionId))
            logInfo("api: session %lld deleted", static_cast<long long>(sessionId));
          else
            out = {CommandOutcome::NotFound, "no session " + std::to_string(sessionId), sessionId};
        } catch (const StorageError& e) {
          loopStorage_.reset();
          out = {CommandOutcome::Unavailable, e.what(), sessionId};
        }
      }
      // Said, not hidden: the images are gone but the session stays (a retry deletes it).
      if (out.outcome != CommandOutcome::Accepted && imagesRemoved) {
        logWarning("api: session %lld: recording removed but the session kept: %s",
                   static_cast<long long>(sessionId), out.reason.c_str());
        out.reason += " (its recording was removed; delete again to remove the session)";
      }
      reply(out);
    });
  }

 private:
  static constexpr double kLoopAnswer_s = 5.0;  // as long as the server waits for a command

  struct Deletable {
    CommandReply refusal;  // outcome Accepted: it may be deleted
    std::string recordingPath;
  };

  // Loop thread: no session can start or stop while this runs.
  Deletable checkDeletable(int64_t sessionId) {
    Deletable d;
    CommandReply& out = d.refusal;
    out.sessionId = sessionId;
    try {
      if (!loopStorage_) loopStorage_ = std::make_unique<Storage>(databasePath_);
      const auto session = loopStorage_->session(sessionId);
      const auto job = loopStorage_->jobForSession(sessionId);
      if (!session) {
        out.outcome = CommandOutcome::NotFound;
        out.reason = "no session " + std::to_string(sessionId);
      } else if (session->state == SessionState::Recording ||
                 appliance_.status().sessionId == sessionId) {
        out.outcome = CommandOutcome::Conflict;
        out.reason = "session " + std::to_string(sessionId) + " is recording: stop it first";
      } else if (session->state == SessionState::Processing ||
                 (job && job->state == JobState::Running)) {
        out.outcome = CommandOutcome::Conflict;
        out.reason = "session " + std::to_string(sessionId) + " is being processed";
      } else {
        d.recordingPath = session->recordingPath;
      }
    } catch (const StorageError& e) {
      loopStorage_.reset();
      out.outcome = CommandOutcome::Unavailable;
      out.reason = e.what();
    }
    return d;
  }

  Appliance& appliance_;
  std::string databasePath_;
  std::string recordingsDir_;
  std::function<void()> onAcknowledged_;
  std::unique_ptr<Storage> loopStorage_;  // loop thread only
};

}  // namespace

std::unique_ptr<ApiBackend> makeApplianceApiBackend(Appliance& appliance, std::string databasePath,
                                                    std::string recordingsDir,
                                                    std::function<void()> onAcknowledged) {
  return std::make_unique<ApplianceApiBackend>(appliance, std::move(databasePath),
                                               std::move(recordingsDir), std::move(onAcknowledged));
}

ApiSettings apiSettingsFrom(const DaemonConfig& config) {
  ApiSettings s;
  s.listen = config.api.listen;
  s.stateDir = config.storage.stateDir;
  s.databasePath = config.databasePath();
  s.tokenFile = config.api.tokenFile;
  s.tlsCert = config.api.tlsCert;
  s.tlsKey = config.api.tlsKey;
  s.tlsSelfSigned = config.api.tls == "self-signed";
  s.maxConnections = config.api.maxConnections;
  s.maxConnectionsPerAddress = config.api.maxConnectionsPerAddress;
  s.requestTimeout_s = config.api.requestTimeout_s;
  s.readTimeout_s = config.api.idleTimeout_s;
  return s;
}

namespace {

// How long a failed API start waits before the next attempt. What fails at boot gets better
// on its own within seconds to a minute (DHCP hands out the LAN address of [api] listen, a
// program holding the port exits, a deploy step writes the TLS files), so 10 s keeps a
// dashboard that has been down since boot at most 10 s behind the network: about one page
// reload. An attempt costs a bind() and reading the token (and TLS) files, on the loop, a
// few milliseconds every 10 s; the log says each reason once, so retrying never floods it.
constexpr double kApiRetry_s = 10.0;

// Starts the server, and again every kApiRetry_s until it listens. Loop thread.
// "Log a problem and carry on": the button, capture and the nightly jobs do not need the
// dashboard, and a taken port must not cost a clinic its recordings.
class ApiStarter {
 public:
  ApiStarter(Appliance& appliance, ApiServer& server) : appliance_(appliance), server_(server) {}

  void attempt() {
    try {
      server_.start();  // says "api: listening on URL" and writes api.port
    } catch (const std::exception& e) {
      if (e.what() != lastError_) {  // once per distinct reason
        lastError_ = e.what();
        logError("api: %s; running without the REST API, trying again every %.0f s", e.what(),
                 kApiRetry_s);
      }
      appliance_.postAfter(kApiRetry_s, [this] { attempt(); });
    }
  }

 private:
  Appliance& appliance_;
  ApiServer& server_;
  std::string lastError_;
};

}  // namespace

int runApplianceWithApi(Appliance& appliance, const DaemonConfig& config) {
  SessionRetention retention(config.databasePath(), config.recordingsPath(),
                             config.storage.retentionDays);
  const std::unique_ptr<ApiBackend> backend = makeApplianceApiBackend(
      appliance, config.databasePath(), config.recordingsPath(), [&retention] { retention.wake(); });
  ApiServer server(apiSettingsFrom(config), *backend);
  ApiStarter starter(appliance, server);
  appliance.post([&] { starter.attempt(); });
  // After start-up, as the server: the database is open and migrated by then, and retention
  // only ever opens it.
  appliance.post([&] { retention.start(); });
  appliance.onReload([&] { server.reloadToken(); });
  const int rc = appliance.run();  // no timer fires after it returns: starter is done
  server.stop();
  retention.stop();
  return rc;
}

}  // namespace armcap::daemon
