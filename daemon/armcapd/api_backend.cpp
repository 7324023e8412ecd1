// The REST API's view of armcapd: commands posted to the appliance's loop, its status copy.
#include <armcap/daemon/api_backend.h>

#include <armcap/daemon/log.h>
#include <armcap/daemon/storage.h>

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
  ApplianceApiBackend(Appliance& appliance, std::string databasePath)
      : appliance_(appliance), databasePath_(std::move(databasePath)) {}

  StatusSnapshot status() override { return appliance_.status(); }

  void startSession(CommandReplyFn reply) override {
    appliance_.requestStart([reply](const SessionReply& r) { reply(fromSessionReply(r)); });
  }

  void stopSession(CommandReplyFn reply) override {
    appliance_.requestStop([reply](const SessionReply& r) { reply(fromSessionReply(r)); });
  }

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

  void deleteSession(int64_t sessionId, CommandReplyFn reply) override {
    // On the loop thread: no session can start or stop between the check and the delete.
    appliance_.post([this, sessionId, reply] {
      CommandReply out;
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
        } else if (!loopStorage_->deleteSession(sessionId)) {
          out.outcome = CommandOutcome::NotFound;
          out.reason = "no session " + std::to_string(sessionId);
        } else {
          logInfo("api: session %lld deleted", static_cast<long long>(sessionId));
        }
      } catch (const StorageError& e) {
        loopStorage_.reset();
        out.outcome = CommandOutcome::Unavailable;
        out.reason = e.what();
      }
      reply(out);
    });
  }

 private:
  Appliance& appliance_;
  std::string databasePath_;
  std::unique_ptr<Storage> loopStorage_;  // loop thread only
};

}  // namespace

std::unique_ptr<ApiBackend> makeApplianceApiBackend(Appliance& appliance,
                                                    std::string databasePath) {
  return std::make_unique<ApplianceApiBackend>(appliance, std::move(databasePath));
}

ApiSettings apiSettingsFrom(const DaemonConfig& config) {
  ApiSettings s;
  s.listen = config.api.listen;
  s.stateDir = config.storage.stateDir;
  s.databasePath = config.databasePath();
  s.tokenFile = config.api.tokenFile;
  s.tlsCert = config.api.tlsCert;
  s.tlsKey = config.api.tlsKey;
  return s;
}

int runApplianceWithApi(Appliance& appliance, const DaemonConfig& config) {
  const std::unique_ptr<ApiBackend> backend =
      makeApplianceApiBackend(appliance, config.databasePath());
  ApiServer server(apiSettingsFrom(config), *backend);
  appliance.post([&] {
    try {
      server.start();
    } catch (const std::exception& e) {
      // "Log a problem and carry on": the button, capture and the nightly jobs do not need
      // the dashboard, and a taken port must not cost a clinic its recordings.
      logError("api: %s; running without the REST API", e.what());
    }
  });
  const int rc = appliance.run();
  server.stop();
  return rc;
}

}  // namespace armcap::daemon
